"""The per-plane reachability map builder (`hwall map build`); see docs/map_builder.md.

    from hwall_py.mapbuild import BuildSettings, build_map
    contents, report = build_map(BuildSettings(urdf_path="description/hwall_rig.urdf"), "maps/x.hwmap")
"""

from hwall_py.mapbuild.builder import BuildError, BuildReport, BuildSettings, build_map, recommend_lookup_margin
from hwall_py.mapbuild.orientation import AlgorithmParams

__all__ = ["AlgorithmParams", "BuildError", "BuildReport", "BuildSettings", "build_map", "recommend_lookup_margin"]
