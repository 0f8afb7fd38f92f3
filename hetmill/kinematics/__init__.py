"""Kinematics stage: fields -> stream function -> closed streamlines -> equal-mass
material points -> Voronoi graph (docs/kinematics.md, SPEC section 2)."""
from .drum import DrumParameters, rigid_rotation_fields, rolling_drum_fields
from .fields import GridFields
from .pipeline import KinematicsResult, diffusivity, run_kinematics

__all__ = ["DrumParameters", "GridFields", "KinematicsResult", "diffusivity", "rigid_rotation_fields",
           "rolling_drum_fields", "run_kinematics"]
