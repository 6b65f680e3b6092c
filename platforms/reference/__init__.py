"""The ``reference`` platform: readable numpy kernels, the ground truth."""

from .mobility import mobility_apply, mobility_matrix, mobility_pair_blocks

PLATFORM_NAME = "reference"

__all__ = ["mobility_apply", "mobility_matrix", "mobility_pair_blocks", "PLATFORM_NAME"]
