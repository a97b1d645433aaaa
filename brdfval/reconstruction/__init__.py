"""Sparse reconstruction: periodic thin-plate splines per azimuthal subspace (Sections 5-6)."""

from brdfval.reconstruction.reconstruct import (
    merge_duplicates,
    reconstruct,
    reconstruct_pattern,
    reconstruct_samples,
)
from brdfval.reconstruction.subspaces import Subspace, assemble_table, locate, subspace_index, subspaces
from brdfval.reconstruction.tps import IncrementalSpline, reconstruct_subspace

__all__ = [
    "reconstruct",
    "reconstruct_samples",
    "reconstruct_pattern",
    "merge_duplicates",
    "reconstruct_subspace",
    "IncrementalSpline",
    "Subspace",
    "subspaces",
    "subspace_index",
    "locate",
    "assemble_table",
]
