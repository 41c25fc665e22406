"""Write the map files (PGM, map_server YAML, JSON sidecar, storey index) all-or-nothing."""
import json
import os
import shutil
import tempfile

import yaml


def yaml_number(value):
    """Shortest round-trip form of a float, as map_server and yaml-cpp read it."""
    return repr(round(float(value), 6) + 0.0)  # + 0.0 turns -0.0 into 0.0


def yaml_string(value):
    """A double-quoted YAML scalar (JSON string syntax is valid YAML)."""
    return json.dumps("" if value is None else str(value), ensure_ascii=False)


def yaml_plain(text):
    """A plain scalar, quoted only where a YAML reader would not read it back as this string
    (a storey named 0, a model named 487)."""
    try:
        plain_ok = yaml.safe_load(text) == text and ":" not in text and "#" not in text
    except yaml.YAMLError:
        plain_ok = False
    return text if plain_ok else yaml_string(text)


def write_pgm(path, grid):
    """Binary P5, 8 bit; grid row 0 is the image's top row (largest y)."""
    height, width = grid.shape
    with open(path, "wb") as stream:
        stream.write(f"P5\n{width} {height}\n255\n".encode("ascii"))
        stream.write(grid.astype("uint8").tobytes())


def write_map_yaml(path, image_name, frame):
    origin = f"[{yaml_number(frame.origin_x)}, {yaml_number(frame.origin_y)}, 0.0]"
    with open(path, "w", encoding="utf-8") as stream:
        stream.write(
            f"image: {yaml_plain(image_name)}\n"
            f"resolution: {yaml_number(frame.resolution)}\n"
            f"origin: {origin}\n"
            "negate: 0\n"
            "occupied_thresh: 0.65\n"
            "free_thresh: 0.196\n"
            "mode: trinary\n"
        )


def write_json(path, document):
    with open(path, "w", encoding="utf-8") as stream:
        json.dump(document, stream, indent=2, ensure_ascii=False)
        stream.write("\n")


def write_storey_index(path, model, ifc_path, schema, frame_id, frame, cut_height, entries):
    """The storey set: one frame for all maps, storeys by elevation, files relative to the index."""
    lines = [
        f"model: {yaml_plain(model)}",
        f"ifc: {yaml_string(ifc_path)}",
        f"schema: {schema}",
        f"frame_id: {yaml_string(frame_id)}",
        f"resolution: {yaml_number(frame.resolution)}",
        f"origin: [{yaml_number(frame.origin_x)}, {yaml_number(frame.origin_y)}, 0.0]",
        f"width: {frame.width}",
        f"height: {frame.height}",
        f"cut_height: {yaml_number(cut_height)}",
        "storeys:",
    ]
    for entry in entries:
        lines += [
            f"  - name: {yaml_string(entry['name'])}",
            f"    id: {yaml_plain(entry['id'])}",
            f"    elevation: {yaml_number(entry['elevation'])}",
            f"    map: {yaml_plain(entry['map'])}",
            f"    semantics: {yaml_plain(entry['semantics'])}",
            f"    preview: {yaml_plain(entry['preview'])}",
        ]
    with open(path, "w", encoding="utf-8") as stream:
        stream.write("\n".join(lines) + "\n")


class StagedOutput:
    """Files are written into a hidden folder inside the output folder and moved into place only when
    the whole run succeeded; on failure nothing that this run created is left behind."""

    def __init__(self, out_dir):
        self.out_dir = os.path.abspath(out_dir)
        self._created = []
        self.staging = None

    def __enter__(self):
        missing, head = [], self.out_dir
        while not os.path.exists(head):
            missing.append(head)
            head = os.path.dirname(head)
        os.makedirs(self.out_dir, exist_ok=True)
        self._created = list(reversed(missing))
        self.staging = tempfile.mkdtemp(prefix=".ifc2ogm-", dir=self.out_dir)
        return self

    def path(self, name):
        return os.path.join(self.staging, name)

    def commit(self):
        for name in sorted(os.listdir(self.staging)):
            os.replace(os.path.join(self.staging, name), os.path.join(self.out_dir, name))
        os.rmdir(self.staging)
        self.staging = None

    def __exit__(self, exc_type, exc, tb):
        if self.staging is not None:
            shutil.rmtree(self.staging, ignore_errors=True)
            self.staging = None
        if exc_type is not None:
            for folder in reversed(self._created):
                try:
                    os.rmdir(folder)
                except OSError:
                    break
        return False
