"""Offline studies of a plant: dynamic-singularity maps, Cartesian regions, paths."""

from freeswing.analysis.certify import PathCertificate, certify_path, certify_source
from freeswing.analysis.regions import (
    RegionMap,
    cartesian_regions,
    planar_chain_workspace,
    region_map_for_arm,
)
from freeswing.analysis.singularity import (
    DEFAULT_RESOLUTION_DEG,
    InvariantJoint,
    SampledJoint,
    SingularityMap,
    singularity_map,
)

__all__ = [
    "DEFAULT_RESOLUTION_DEG",
    "InvariantJoint",
    "PathCertificate",
    "RegionMap",
    "SampledJoint",
    "SingularityMap",
    "cartesian_regions",
    "certify_path",
    "certify_source",
    "planar_chain_workspace",
    "region_map_for_arm",
    "singularity_map",
]
