"""Bad input gives one error line naming the file, exit code 2, and leaves no output behind."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ifc2ogm_outputs import PACKAGE_PYTHON, run_ifc2ogm
from synthetic_ifc import build_model_with_absurd_storey, build_model_without_storeys, build_model_without_walls

LAUNCHER = PACKAGE_PYTHON.parent / "scripts" / "ifc2ogm.in"


def _png(path):
    import zlib
    import struct

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    header = struct.pack(">IIBBBBB", 1, 1, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(b"\0\0")) + chunk(b"IEND", b""))


def _make_bad_input(kind, folder, synthetic_ifc):
    """The bad file for one case and the words its message must contain."""
    path = folder / f"{kind}.ifc"
    text = Path(synthetic_ifc).read_text()
    if kind == "missing":
        return path, "not found"
    if kind == "empty":
        path.write_bytes(b"")
        return path, "empty"
    if kind == "truncated":
        path.write_text(text[: len(text) // 2])
        return path, "truncated"
    if kind == "garbage":
        path.write_bytes(bytes((i * 7919) % 251 for i in range(4000)))
        return path, "not an IFC file"
    if kind == "png":
        _png(path)
        return path, "PNG"
    if kind == "ifc2x_schema":
        path.write_text(text.replace("FILE_SCHEMA(('IFC4'))", "FILE_SCHEMA(('IFC2X'))"))
        return path, "unsupported schema IFC2X"
    if kind == "no_walls":
        return build_model_without_walls(path), "no walls"
    if kind == "no_storeys":
        return build_model_without_storeys(path), "no IfcBuildingStorey"
    raise ValueError(kind)


def _snapshot(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*"))


def _assert_clean_error(run, path, words):
    assert run.code == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr  # one line, no traceback
    assert lines[0].startswith("ifc2ogm: error: ")
    assert Path(path).name in lines[0] and words in lines[0], lines[0]
    assert run.stdout == ""


BAD_FILES = ["missing", "empty", "truncated", "garbage", "png", "ifc2x_schema", "no_walls", "no_storeys"]


@pytest.mark.parametrize("kind", BAD_FILES)
def test_bad_model_is_rejected_without_output(kind, tmp_path, synthetic_ifc):
    path, words = _make_bad_input(kind, tmp_path, synthetic_ifc)
    out = tmp_path / "maps"
    out.mkdir()
    (out / "earlier_map.yaml").write_text("image: earlier.pgm\n")
    before = _snapshot(out)
    _assert_clean_error(run_ifc2ogm(path, "--out", out), path, words)
    assert _snapshot(out) == before


@pytest.mark.parametrize("kind", ["missing", "truncated", "no_walls"])
def test_failed_run_does_not_create_the_output_folder(kind, tmp_path, synthetic_ifc):
    path, words = _make_bad_input(kind, tmp_path, synthetic_ifc)
    out = tmp_path / "new" / "maps"
    _assert_clean_error(run_ifc2ogm(path, "--out", out), path, words)
    assert not (tmp_path / "new").exists()


@pytest.mark.parametrize("elevation", [3000.0, -2500.0, 1e9])
def test_storey_with_absurd_elevation_is_rejected_naming_it(elevation, tmp_path):
    # Found after triangulation (it takes the model's geometry): --quiet keeps the progress lines out.
    path = build_model_with_absurd_storey(tmp_path / "typo.ifc", elevation)
    out = tmp_path / "maps"
    run = run_ifc2ogm(path, "--out", out, "--quiet")
    _assert_clean_error(run, path, f"storey 'Typo Floor' (id Typo_Floor): elevation {elevation:.2f} m is")
    line = run.stderr.strip()
    assert "outside the model's geometry (z 0.00 .. 3.00 m)" in line and "--storey" in line, line
    assert not out.exists()


def test_storey_with_absurd_elevation_can_be_left_out(tmp_path):
    path = build_model_with_absurd_storey(tmp_path / "typo.ifc", 3000.0)
    out = tmp_path / "maps"
    run = run_ifc2ogm(path, "--out", out, "--storey", "Ground Floor")
    assert run.code == 0, run.stderr
    index = (out / "typo.storeys.yaml").read_text()
    assert "Ground_Floor" in index and "Typo" not in index


def _non_utf8(folder, name):
    """A path whose last component holds the byte 0xE9 (Latin-1 e-acute): not valid UTF-8."""
    return Path(os.fsdecode(os.fsencode(str(folder)) + b"/" + name))


def test_ifc_path_that_is_not_utf8_is_rejected_naming_it(tmp_path, synthetic_ifc):
    path = _non_utf8(tmp_path, b"caf\xe9.ifc")
    path.write_bytes(Path(synthetic_ifc).read_bytes())
    out = tmp_path / "maps"
    run = run_ifc2ogm(path, "--out", out)
    assert run.code == 2, run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1, run.stderr
    # The name is shown with the byte escaped, so the line itself is printable UTF-8.
    assert "caf\\xe9.ifc: the path is not valid UTF-8" in lines[0], lines[0]
    lines[0].encode("utf-8")
    assert not out.exists()


def test_output_folder_that_is_not_utf8_works(tmp_path, synthetic_ifc):
    out = _non_utf8(tmp_path, b"kart\xe9n")
    run = run_ifc2ogm(synthetic_ifc, "--out", out, "--storey", "Ground Floor")
    assert run.code == 0, run.stderr
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted(
        ["synthetic.storeys.yaml"] + [f"synthetic_Ground_Floor.{k}" for k in ("pgm", "yaml", "png", "json")]
    ), names


@pytest.mark.parametrize(
    "options,words",
    [
        (["--storey", "Attic"], "unknown storey 'Attic'; available storeys: 'Ground Floor' (id Ground_Floor, 0.00 m)"),
        (["--storey", "Ground Floor", "Cellar"], "unknown storey 'Cellar'"),
        (["--incline", "Cellar=1,0"], "unknown storey 'Cellar'"),
        (["--resolution", "0"], "--resolution must be a positive number"),
        (["--resolution", "-0.05"], "--resolution must be a positive number"),
        (["--height", "0"], "--height must be a positive number"),
        (["--height", "-1"], "--height must be a positive number"),
    ],
)
def test_bad_option_is_rejected_without_output(options, words, tmp_path, synthetic_ifc):
    out = tmp_path / "maps"
    out.mkdir()
    run = run_ifc2ogm(synthetic_ifc, "--out", out, *options)
    _assert_clean_error(run, synthetic_ifc, words)
    assert "Ramp Floor" in run.stderr or "storey" not in words
    assert _snapshot(out) == []


def _launcher(tmp_path, python):
    script = LAUNCHER.read_text()
    assert script.startswith("#!@BIM_TOOLS_PYTHON@\n")
    script = script.replace("@BIM_TOOLS_PYTHON@", python).replace("@BIM_PYTHON_SOURCE_DIR@", str(PACKAGE_PYTHON))
    path = tmp_path / "ifc2ogm"
    path.write_text(script)
    path.chmod(0o755)
    return path


def _clean_env():
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    return env


def test_launcher_finds_the_package_from_the_source_tree(tmp_path):
    launcher = _launcher(tmp_path, sys.executable)
    missing = tmp_path / "absent.ifc"
    done = subprocess.run(
        [str(launcher), str(missing), "--out", str(tmp_path / "maps")],
        capture_output=True, text=True, env=_clean_env(), cwd=tmp_path, timeout=120,
    )
    assert done.returncode == 2, done.stderr
    assert f"ifc2ogm: error: {missing}: file not found" in done.stderr


def test_launcher_explains_a_missing_ifcopenshell(tmp_path):
    bare_python = "/usr/bin/python3"
    probe = subprocess.run([bare_python, "-c", "import ifcopenshell"], capture_output=True, env=_clean_env())
    if not os.path.exists(bare_python) or probe.returncode == 0:
        pytest.skip("needs a Python without IfcOpenShell at /usr/bin/python3")
    launcher = _launcher(tmp_path, bare_python)
    done = subprocess.run(
        [str(launcher), "model.ifc", "--out", str(tmp_path)], capture_output=True, text=True, env=_clean_env(), timeout=60
    )
    assert done.returncode == 2
    assert done.stderr.strip().startswith("ifc2ogm needs IfcOpenShell: run scripts/setup.sh")
    assert "Traceback" not in done.stderr
