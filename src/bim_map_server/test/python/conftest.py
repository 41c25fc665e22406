"""Shared fixtures of the ifc2ogm tests: the package on sys.path, the synthetic model, the bundled models."""
import os
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
PACKAGE_PYTHON = HERE.parents[1] / "src"  # src/bim_map_server/src holds the bim_map_server package
for path in (PACKAGE_PYTHON, HERE):
    if str(path) not in sys.path:
        sys.path.insert(0, str(path))

from synthetic_ifc import build_synthetic_building  # noqa: E402

IFC_DIR = Path(os.environ.get("BIM_IFC_DIR", "/work/shared/data/ifc"))


@pytest.fixture(scope="session")
def synthetic_ifc(tmp_path_factory):
    return build_synthetic_building(tmp_path_factory.mktemp("synthetic") / "synthetic.ifc")


@pytest.fixture(scope="session")
def ifc_dir():
    if not IFC_DIR.is_dir():
        pytest.skip(f"bundled IFC models not found in {IFC_DIR} (set BIM_IFC_DIR)")
    return IFC_DIR
