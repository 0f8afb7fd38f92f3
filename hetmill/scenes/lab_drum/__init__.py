"""The lab-drum scene (paper section 4): its parameters (params), its run (run) and its
outputs (output)."""
