"""Independent verification of reachability maps (docs/map_check.md).

ik: numerical IK on a Pinocchio model of the URDF, batched in numpy (no CasADi, nothing shared
    with the builder); oracle: what the checks ask (IK, or exact balls for synthetic maps);
check: `hwall map check` (precision, recall, boundary error, spikes); compare: `hwall map
compare` against the H-Wall authors' published maps; bruteforce: small maps by dense sampling;
cli: the argparse parts the `hwall` command line wires in.
"""

from hwall_py.mapcheck.check import CheckReport, CheckSettings, check_map_file, oracle_for_map, run_check
from hwall_py.mapcheck.ik import ArmKinematics, IkOptions, IkResult, PanelIk
from hwall_py.mapcheck.oracle import BallOracle, IkOracle, IkOracleSpec

__all__ = ["ArmKinematics", "BallOracle", "CheckReport", "CheckSettings", "IkOptions", "IkOracle", "IkOracleSpec",
           "IkResult", "PanelIk", "check_map_file", "oracle_for_map", "run_check"]
