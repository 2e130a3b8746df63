"""The model zoo: one file per family."""

from .beam import EulerBernoulliBeam, ExactBeam, NoShearBeam
from .chain import PlanarChain, UniversalJointChain
from .hub import Hub
from .inextensible import InextensibleBeam
from .rod import LongitudinalRod, ShearBeam
from .string import RotatingString, StringSpeedWarning
from .disc import RadialSpringDisc, TransverseSpringDisc
from .pendulum import BeadOnHoop, PlanarPendulum, UniversalJointPendulum
from .rigid_body import RigidBodySpringMass

__all__ = [
    "BeadOnHoop",
    "EulerBernoulliBeam",
    "ExactBeam",
    "Hub",
    "InextensibleBeam",
    "LongitudinalRod",
    "NoShearBeam",
    "PlanarChain",
    "PlanarPendulum",
    "RadialSpringDisc",
    "RigidBodySpringMass",
    "RotatingString",
    "ShearBeam",
    "StringSpeedWarning",
    "TransverseSpringDisc",
    "UniversalJointChain",
    "UniversalJointPendulum",
]
