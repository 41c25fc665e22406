"""Shared fixtures of the scenario bench's tests. They need the workspace built and sourced
(`source install/setup.bash`: simulate_run, ifc2ogm, rosbag, roscore) and the shared IFC models beside the
checkout (../shared/data/ifc, or BENCH_IFC=MODEL.ifc)."""
from __future__ import annotations

import os
import sys
from dataclasses import replace

import pytest

BENCH = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, BENCH)

from scenario_bench.ros_tools import ToolError, find_executable  # noqa: E402
from scenario_bench.scenario import ScenarioConfig, build_scenarios  # noqa: E402
from scenario_bench.storey import convert_ifc  # noqa: E402

FZK = os.environ.get("BENCH_IFC", os.path.normpath(os.path.join(BENCH, "..", "..", "shared", "data", "ifc",
                                                               "AC20-FZK-Haus.ifc")))
ROUTE_SECONDS = 60.0


@pytest.fixture(scope="session")
def workspace():
    try:
        return {"simulate_run": find_executable("ogm2pgbm", "simulate_run"),
                "ifc2ogm": find_executable("bim_map_server", "ifc2ogm")}
    except ToolError as e:
        pytest.fail(f"{e} (the bench tests run against the built workspace)")


@pytest.fixture(scope="session")
def storey(workspace, tmp_path_factory):
    if not os.path.isfile(FZK):
        pytest.fail(f"{FZK}: the FZK-Haus IFC model is missing (set BENCH_IFC)")
    return convert_ifc(FZK, str(tmp_path_factory.mktemp("design")), "Erdgeschoss", log=lambda *_: None)


def scenario_config(seed: int = 1) -> ScenarioConfig:
    cfg = ScenarioConfig(seed=seed)
    cfg.route = replace(cfg.route, duration=ROUTE_SECONDS)
    return cfg


@pytest.fixture(scope="session")
def scen(storey):
    return build_scenarios(storey, scenario_config(1), log=lambda *_: None)
