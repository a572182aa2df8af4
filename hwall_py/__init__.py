"""hwall: encountered-type haptic walls with a torque-sensing arm.

`from hwall_py import ReachabilityMap` is the entry point for map queries; the subpackages
hold the robot description (description), the map file format and maps (maps), and the
command line (cli). The compiled core is hwall_py._core (built by `make build`).
"""

__version__ = "0.1.0"
__all__ = ["ReachabilityMap", "__version__"]


def __getattr__(name: str):
    # Imported lazily so that the pure-Python parts (URDF generator, map file reader) work
    # even where the C++ module has not been built.
    if name == "ReachabilityMap":
        from hwall_py.maps.reachability import ReachabilityMap

        return ReachabilityMap
    raise AttributeError(f"module 'hwall_py' has no attribute {name!r}")
