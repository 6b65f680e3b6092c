"""The ``reference`` platform: readable numpy kernels, the ground truth."""

from .constraints import (
    constraint_gradients,
    constraint_singularities,
    constraint_values,
    stage_one_sweep,
)
from .mobility import mobility_apply, mobility_matrix, mobility_pair_blocks

PLATFORM_NAME = "reference"

__all__ = [
    "mobility_apply",
    "mobility_matrix",
    "mobility_pair_blocks",
    "constraint_values",
    "constraint_gradients",
    "constraint_singularities",
    "stage_one_sweep",
    "PLATFORM_NAME",
]
