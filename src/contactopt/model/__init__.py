"""contactopt.model: rigid-body systems with contact (thesis 3.1).

Build a :class:`KinematicTree`, add contacts and constraints, and wrap it in a
:class:`ContactSystem`; or load a URDF with :func:`load_urdf`.
"""
from .constraints import (Ellipse, JointLimit, LoopClosure, PointContact, ShapeContact,
                          friction_basis_2d)
from .system import ContactInfo, ContactSystem
from .terrain import FlatTerrain, InclinedPlane, PiecewiseFlat, step_terrain
from .tree import WORLD, Base, Body, Joint, JointType, KinematicTree, fixed, prismatic, revolute
from .urdf import load_urdf

__all__ = ["Base", "Body", "ContactInfo", "ContactSystem", "Ellipse", "FlatTerrain",
           "InclinedPlane", "Joint", "JointLimit", "JointType", "KinematicTree",
           "LoopClosure", "PiecewiseFlat", "PointContact", "ShapeContact", "WORLD", "fixed",
           "friction_basis_2d", "load_urdf", "prismatic", "revolute", "step_terrain"]
