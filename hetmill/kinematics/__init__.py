"""Kinematics stage: fields -> stream function -> closed streamlines -> equal-mass
material points -> Voronoi graph (docs/kinematics.md, docs/model.md §2). Its input is a
coarse_grain.Fields (a DEM's fields.npz, or the analytic drum field of drum.py)."""
from .drum import DrumParameters, rigid_rotation_fields, rolling_drum_fields
from .pipeline import KinematicsResult, run_kinematics
from .synthetic import synthetic_mill_kinematics

__all__ = ["DrumParameters", "KinematicsResult", "rigid_rotation_fields",
           "rolling_drum_fields", "run_kinematics", "synthetic_mill_kinematics"]
