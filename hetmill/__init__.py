"""hetmill: heterarchical stochastic model of crushing, segregation and mixing in rotary mills."""
