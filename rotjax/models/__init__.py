"""The model zoo: one file per family."""

from .chain import PlanarChain, UniversalJointChain
from .hub import Hub
from .disc import RadialSpringDisc, TransverseSpringDisc
from .pendulum import BeadOnHoop, PlanarPendulum, UniversalJointPendulum
from .rigid_body import RigidBodySpringMass

__all__ = [
    "BeadOnHoop",
    "Hub",
    "PlanarChain",
    "PlanarPendulum",
    "RadialSpringDisc",
    "RigidBodySpringMass",
    "TransverseSpringDisc",
    "UniversalJointChain",
    "UniversalJointPendulum",
]
