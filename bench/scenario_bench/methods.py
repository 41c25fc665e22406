"""The method registry (bench/methods.yaml): which localizers the bench runs and how.

Each entry names a kind (tracking: started at the true initial pose; global: started without a pose;
offline: computed from the bag, like dead reckoning), how to start it (a launch file with arguments) and
where its estimate appears (a pose topic, or tf map -> odom composed with the run's odometry). Placeholders
in arguments: {map} {pbstream} {x0} {y0} {yaw0} {seed} {run} {bench} {workspace} {sequence}.
"""
from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

import yaml

from .ros_tools import package_available

KINDS = ("tracking", "global", "offline")
OFFLINE_ESTIMATORS = ("odometry",)
DEFAULT_PLAY_TOPICS = ["/scan", "/odom", "/tf", "/tf_static"]


class RegistryError(Exception):
    pass


@dataclass
class Method:
    name: str
    kind: str
    description: str = ""
    estimator: str = ""                 # offline methods
    launch: list[str] = field(default_factory=list)  # [package, file.launch] or [path]
    args: dict[str, str] = field(default_factory=dict)
    estimate_topic: str = ""            # a pose topic, or
    estimate_tf: tuple[str, str] = ()   # (map frame, odom frame)
    tf_time_offset: float = 0.0         # s subtracted from map -> odom stamps (transform_tolerance)
    stochastic: bool = False
    requires: list[str] = field(default_factory=list)  # packages that must be installed (rospack find)
    package_path: list[str] = field(default_factory=list)  # prepended to ROS_PACKAGE_PATH
    play_topics: list[str] = field(default_factory=lambda: list(DEFAULT_PLAY_TOPICS))
    ready_topic: str = "/scan"          # playback starts once a node subscribes to it
    startup_timeout: float = 60.0       # s
    # The same method in-process, without ROS: a command that reads the sequence's bag ({bag}) and writes its
    # estimates to {estimates} (graph_localizer_replay / gmcl_replay --estimates: what the nodelet publishes).
    replay: list[str] = field(default_factory=list)

    def unavailable(self, values: dict) -> str | None:
        """Why the method cannot run here (None when it can)."""
        for req in self.requires:
            req = expand(req, values)
            if "/" in req:
                if not os.path.exists(req):
                    return f"{req} does not exist"
            elif not package_available(req, [expand(p, values) for p in self.package_path]):
                return f"package {req} is not installed (rospack find {req} failed)"
        if self.launch and len(self.launch) == 1:
            path = expand(self.launch[0], values)
            if not os.path.isfile(path):
                return f"launch file {path} does not exist"
        return None

    def launch_command(self, values: dict) -> list[str]:
        cmd = ["roslaunch"] + [expand(x, values) for x in self.launch]
        cmd += [f"{k}:={expand(str(v), values)}" for k, v in self.args.items()]
        return cmd

    def needs(self, placeholder: str) -> bool:
        text = " ".join(list(self.launch) + [str(v) for v in self.args.values()] + list(self.replay))
        return "{" + placeholder + "}" in text

    def replay_command(self, values: dict) -> list[str]:
        """The replay's command line; its first word is `PACKAGE/EXECUTABLE` (found like rosrun)."""
        from .ros_tools import find_executable
        pkg, exe = self.replay[0].split("/", 1)
        return [find_executable(pkg, exe)] + [expand(x, values) for x in self.replay[1:]]


_PLACEHOLDER = re.compile(r"\{([a-z0-9_]+)\}")


def expand(text: str, values: dict) -> str:
    def sub(m):
        key = m.group(1)
        if key not in values:
            raise RegistryError(f"unknown placeholder {{{key}}} in '{text}' (known: "
                                f"{', '.join('{%s}' % k for k in sorted(values))})")
        return str(values[key])
    return _PLACEHOLDER.sub(sub, text)


def load_registry(path: str) -> dict[str, Method]:
    try:
        with open(path) as f:
            doc = yaml.safe_load(f)
    except OSError as e:
        raise RegistryError(f"{path}: cannot read the method registry: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise RegistryError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("methods"), dict):
        raise RegistryError(f"{path}: expected a mapping 'methods: {{name: {{kind: ..., ...}}}}'")
    methods = {}
    known = {"kind", "description", "estimator", "launch", "args", "estimate", "stochastic", "requires",
             "package_path", "play_topics", "ready_topic", "startup_timeout", "replay"}
    for name, e in doc["methods"].items():
        where = f"{path}: method '{name}'"
        if not isinstance(e, dict):
            raise RegistryError(f"{where}: expected a mapping")
        unknown = set(e) - known
        if unknown:
            raise RegistryError(f"{where}: unknown key(s) {', '.join(sorted(unknown))} (known: {', '.join(sorted(known))})")
        kind = e.get("kind")
        if kind not in KINDS:
            raise RegistryError(f"{where}: kind must be one of {', '.join(KINDS)}, got {kind!r}")
        m = Method(name=str(name), kind=kind, description=str(e.get("description", "")).strip(),
                   stochastic=bool(e.get("stochastic", False)))
        if kind == "offline":
            m.estimator = str(e.get("estimator", ""))
            if m.estimator not in OFFLINE_ESTIMATORS:
                raise RegistryError(f"{where}: offline methods need estimator: one of {', '.join(OFFLINE_ESTIMATORS)}")
        else:
            launch = e.get("launch")
            if isinstance(launch, str):
                launch = launch.split()
            if not launch or not isinstance(launch, list) or len(launch) > 2:
                raise RegistryError(f"{where}: launch must be 'PACKAGE FILE.launch' or a launch file path")
            m.launch = [str(x) for x in launch]
            args = e.get("args") or {}
            if not isinstance(args, dict):
                raise RegistryError(f"{where}: args must be a mapping name: value")
            m.args = {str(k): "true" if v is True else "false" if v is False else str(v) for k, v in args.items()}
            est = e.get("estimate")
            if isinstance(est, dict) and "topic" in est:
                m.estimate_topic = str(est["topic"])
            elif isinstance(est, dict) and "tf" in est:
                frames = est["tf"]
                if not (isinstance(frames, list) and len(frames) == 2):
                    raise RegistryError(f"{where}: estimate.tf must be [map_frame, odom_frame]")
                m.estimate_tf = (str(frames[0]), str(frames[1]))
                m.tf_time_offset = float(est.get("time_offset", 0.0))
            else:
                raise RegistryError(f"{where}: estimate must be {{topic: /name}} or {{tf: [map, odom]}}")
            m.requires = [str(x) for x in (e.get("requires") or [])]
            m.package_path = [str(x) for x in (e.get("package_path") or [])]
            m.play_topics = [str(x) for x in (e.get("play_topics") or DEFAULT_PLAY_TOPICS)]
            m.ready_topic = str(e.get("ready_topic", "/scan"))
            m.startup_timeout = float(e.get("startup_timeout", 60.0))
            replay = e.get("replay")
            if replay is not None:
                replay = replay.split() if isinstance(replay, str) else [str(x) for x in replay]
                if not replay or "/" not in replay[0]:
                    raise RegistryError(f"{where}: replay must start with PACKAGE/EXECUTABLE")
                m.replay = replay
        methods[m.name] = m
    return methods
