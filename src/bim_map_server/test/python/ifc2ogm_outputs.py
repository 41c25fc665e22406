"""Run ifc2ogm in-process and read back what it wrote (PGM, map yaml, sidecar, storey index)."""
import contextlib
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

FREE, OCCUPIED, UNKNOWN = 254, 0, 205
PACKAGE_PYTHON = Path(__file__).resolve().parents[2] / "src"  # where the bim_map_server package lives


@dataclass
class Run:
    """Exit code and output of one ifc2ogm invocation."""

    code: int
    stdout: str
    stderr: str


def run_ifc2ogm(*args):
    """Runs the command line in this process (no interpreter start-up per call)."""
    from bim_map_server.ifc2ogm.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main([str(a) for a in args])
        except SystemExit as exit_:  # argparse errors
            code = exit_.code
    return Run(code, out.getvalue(), err.getvalue())


def read_pgm(path):
    """A binary P5 8-bit PGM as a (rows, cols) uint8 array, row 0 at the top."""
    data = Path(path).read_bytes()
    fields, pos = [], 0
    while len(fields) < 4:
        while data[pos : pos + 1].isspace():
            pos += 1
        if data[pos : pos + 1] == b"#":
            pos = data.index(b"\n", pos) + 1
            continue
        end = pos
        while not data[end : end + 1].isspace():
            end += 1
        fields.append(data[pos:end])
        pos = end
    magic, width, height, maxval = fields[0], int(fields[1]), int(fields[2]), int(fields[3])
    assert magic == b"P5" and maxval == 255
    pixels = np.frombuffer(data[pos + 1 :], np.uint8)
    assert pixels.size == width * height
    return pixels.reshape(height, width)


@dataclass
class StoreyMap:
    """One storey's written map: grid, map_server yaml, sidecar; looks up cells by world position."""

    yaml_path: Path
    meta: dict
    grid: np.ndarray
    sidecar: dict

    @property
    def resolution(self):
        return self.meta["resolution"]

    def cell(self, x, y):
        x0, y0, _ = self.meta["origin"]
        col = math.floor((x - x0) / self.resolution)
        row = self.grid.shape[0] - 1 - math.floor((y - y0) / self.resolution)
        return row, col

    def at(self, x, y):
        row, col = self.cell(x, y)
        return int(self.grid[row, col])

    def area(self, value):
        return float(np.count_nonzero(self.grid == value)) * self.resolution**2


def load_maps(out_dir, model):
    """The storey index of a run and its storeys' maps, in index order."""
    out_dir = Path(out_dir)
    index = yaml.safe_load((out_dir / f"{model}.storeys.yaml").read_text())
    maps = []
    for entry in index["storeys"]:
        yaml_path = out_dir / entry["map"]
        meta = yaml.safe_load(yaml_path.read_text())
        maps.append(
            StoreyMap(
                yaml_path,
                meta,
                read_pgm(out_dir / meta["image"]),
                json.loads((out_dir / entry["semantics"]).read_text(encoding="utf-8")),
            )
        )
    return index, maps
