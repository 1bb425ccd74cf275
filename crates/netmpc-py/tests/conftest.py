"""Fixtures of the netmpc Python tests (run by scripts/test-python)."""
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[3]
TEXTBOOK = ROOT / "examples" / "textbook"
FIXTURE_DESIGN = ROOT / "crates" / "netmpc-design" / "tests" / "fixtures" / "designs" / "textbook.json"
BAD_MODELS = ROOT / "crates" / "netmpc-design" / "tests" / "fixtures" / "models"

# Summary fields that are wall-clock measurements, not results of the seed.
TIMING_SUMMARY = {"controller_step_ns", "solve_ns", "design_check"}
TIMING_RUN_COLUMNS = ["controller_step_ns_p50", "controller_step_ns_p99",
                      "controller_step_ns_max"]
TIMING_AGGREGATE = {"worst_controller_step_ns", "max_controller_step_ns_p99"}


def _netmpc_bin():
    env = os.environ.get("NETMPC_BIN")
    if env:
        return pathlib.Path(env)
    target = pathlib.Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "netmpc"


@pytest.fixture(scope="session")
def netmpc_bin():
    b = _netmpc_bin()
    if not b.exists():
        pytest.fail(f"{b}: the netmpc CLI is not built (cargo build --release -p netmpc, "
                    "or set NETMPC_BIN)")
    return b


@pytest.fixture(scope="session")
def cli(netmpc_bin):
    def run(*args, check=True):
        p = subprocess.run([str(netmpc_bin), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"netmpc {' '.join(map(str, args))} failed "
                                 f"({p.returncode}):\n{p.stderr}")
        return p
    return run


@pytest.fixture(scope="session")
def fixture_design():
    import netmpc
    return netmpc.load_design(FIXTURE_DESIGN)


@pytest.fixture(scope="session")
def antenna_design():
    """A design made in Python from the Kothare antenna model (a few seconds)."""
    import netmpc
    events = []
    d = netmpc.design(netmpc.load_model(TEXTBOOK / "kothare_antenna.toml"),
                      progress=events.append)
    return d, events
