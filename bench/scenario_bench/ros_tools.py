"""Finding the workspace's tools (rosrun executables, packages) from the sourced environment."""
from __future__ import annotations

import os
import shutil
import subprocess


class ToolError(Exception):
    """A tool the bench needs is not there; the message says what to build or source."""


def find_executable(package: str, name: str) -> str:
    """The path of `rosrun PACKAGE NAME` (catkin installs it to <prefix>/lib/<package>/<name>)."""
    for prefix in filter(None, os.environ.get("CMAKE_PREFIX_PATH", "").split(os.pathsep)):
        path = os.path.join(prefix, "lib", package, name)
        if os.path.isfile(path) and os.access(path, os.X_OK):
            return path
    raise ToolError(f"{package}/{name} not found in CMAKE_PREFIX_PATH: build the workspace (scripts/build.sh) "
                    "and source install/setup.bash")


def package_available(package: str, extra_paths=()) -> bool:
    """Whether `rospack find PACKAGE` succeeds (with `extra_paths` ahead of ROS_PACKAGE_PATH)."""
    rospack = shutil.which("rospack")
    if rospack is None:
        return False
    env = dict(os.environ)
    if extra_paths:
        env["ROS_PACKAGE_PATH"] = os.pathsep.join(list(extra_paths) + [env.get("ROS_PACKAGE_PATH", "")]).rstrip(os.pathsep)
    r = subprocess.run([rospack, "find", package], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    return r.returncode == 0
