"""ROS itself and the message classes iauv speaks, generated from the ``.msg`` files kept in ``ros/msg/``.

ROS 1 is optional. :func:`require_ros` imports ``rospy`` and the standard message packages, or raises a
:class:`iauv.errors.CommandLineError` that says how to install them. :func:`load_messages` generates the
Python classes of ``cola2_msgs`` (cola2's definitions, ``docs/ros.md``) and ``iauv_msgs`` (the topics iauv
adds: detections, the mapped panel, the arm) with genpy, the generator catkin itself calls, into a cache
folder keyed by the definitions' content, and imports them; no catkin workspace is needed::

    ros = require_ros()
    msgs = load_messages()
    nav = msgs.cola2.NavSts()
    print(msgs.cola2.NavSts._md5sum)      # compare with `rosmsg md5 cola2_msgs/NavSts` on a vehicle

ROS checks each message type's MD5 sum when a publisher and a subscriber connect, so a definition that
differs from the vehicle's by one field type does not connect. :func:`md5sums` lists ours;
``python -m iauv.ros.messages`` prints them.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import shutil
import sys
import tempfile
import threading
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

from iauv.errors import CommandLineError

MSG_DIR = Path(__file__).parent / "msg"
PACKAGES = ("cola2_msgs", "iauv_msgs")
# Standard packages the definitions use (their .msg files come with Debian's ros-*-msgs packages).
DEPENDENCIES = ("std_msgs", "geometry_msgs")

INSTALL_HINT = ("ROS 1 is not installed: on Debian 12 run `apt-get install ros-core python3-rospy "
                "python3-genpy python3-rostopic python3-rosmsg python3-std-msgs python3-geometry-msgs "
                "python3-sensor-msgs python3-rosgraph-msgs ros-std-msgs ros-geometry-msgs` "
                "(docs/ros.md: Install)")


@dataclass(frozen=True)
class Ros:
    """The ROS modules iauv uses, imported once."""

    rospy: ModuleType
    std_msgs: ModuleType
    geometry_msgs: ModuleType
    sensor_msgs: ModuleType
    rosgraph_msgs: ModuleType
    rosgraph: ModuleType


@dataclass(frozen=True)
class Messages:
    """The generated message modules: ``cola2`` is ``cola2_msgs.msg``, ``iauv`` is ``iauv_msgs.msg``."""

    cola2: ModuleType
    iauv: ModuleType


_lock = threading.Lock()
_ros: Ros | None = None
_messages: Messages | None = None


def ros_available() -> bool:
    """True when rospy, genpy and the standard message packages import."""
    try:
        require_ros()
        import genpy  # noqa: F401
    except CommandLineError:
        return False
    except ImportError:
        return False
    return True


def require_ros() -> Ros:
    """Import ROS, or raise a :class:`CommandLineError` saying how to install it."""
    global _ros
    if _ros is not None:
        return _ros
    try:
        modules = [importlib.import_module(name) for name in
                   ("rospy", "std_msgs.msg", "geometry_msgs.msg", "sensor_msgs.msg", "rosgraph_msgs.msg",
                     "rosgraph")]
    except ImportError as exc:
        raise CommandLineError(f"{INSTALL_HINT} ({exc.name or exc} is missing)") from None
    _ros = Ros(*modules)
    return _ros


def definitions_digest() -> str:
    """A digest of every kept definition: the cache folder of the generated classes is named after it."""
    h = hashlib.sha256()
    for package in PACKAGES:
        for path in sorted((MSG_DIR / package).glob("*.msg")):
            h.update(f"{package}/{path.name}\n".encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _dependency_dirs() -> dict[str, list[str]]:
    """Where the standard packages' .msg files are: ``ROS_PACKAGE_PATH`` entries, then ``/usr/share``."""
    roots = [p for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p] + ["/usr/share"]
    found: dict[str, list[str]] = {}
    for package in DEPENDENCIES:
        dirs = [str(Path(r) / package / "msg") for r in roots if (Path(r) / package / "msg").is_dir()]
        if not dirs:
            raise CommandLineError(f"the {package} message definitions (.msg files) are not installed: "
                                   f"{INSTALL_HINT}")
        found[package] = dirs[:1]
    return found


def cache_dir() -> Path:
    base = os.environ.get("IAUV_ROS_MSG_CACHE")
    if base:
        return Path(base)
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "iauv" / "ros-msgs"


def generate(outdir: Path) -> None:
    """Generate the Python packages ``cola2_msgs`` and ``iauv_msgs`` under ``outdir`` with genpy."""
    require_ros()
    from genpy.generator import MsgGenerator

    search_path = {package: [str(MSG_DIR / package)] for package in PACKAGES}
    search_path.update(_dependency_dirs())
    for package in PACKAGES:
        files = sorted(str(p) for p in (MSG_DIR / package).glob("*.msg"))
        msg_out = outdir / package / "msg"
        msg_out.mkdir(parents=True, exist_ok=True)
        code = MsgGenerator().generate_messages(package, files, str(msg_out), search_path)
        if code != 0:
            raise RuntimeError(f"genpy could not generate {package} from {MSG_DIR / package}")
        names = sorted(Path(f).stem for f in files)
        (outdir / package / "__init__.py").write_text("", encoding="utf-8")
        (msg_out / "__init__.py").write_text("".join(f"from ._{n} import *\n" for n in names),
                                             encoding="utf-8")


def load_messages() -> Messages:
    """The generated classes, generated on first use (atomically, so concurrent processes can share)."""
    global _messages
    with _lock:
        if _messages is not None:
            return _messages
        target = cache_dir() / definitions_digest()
        if not (target / "iauv_msgs" / "msg" / "__init__.py").is_file():
            target.parent.mkdir(parents=True, exist_ok=True)
            tmp = Path(tempfile.mkdtemp(prefix=".gen-", dir=target.parent))
            try:
                generate(tmp)
                try:
                    os.rename(tmp, target)
                except OSError:          # another process got there first: use its copy
                    if not (target / "iauv_msgs" / "msg" / "__init__.py").is_file():
                        raise
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
        if str(target) not in sys.path:
            sys.path.insert(0, str(target))
        _messages = Messages(importlib.import_module("cola2_msgs.msg"),
                             importlib.import_module("iauv_msgs.msg"))
        return _messages


def md5sums() -> dict[str, str]:
    """``package/Type -> MD5 sum`` of every generated message, as ROS computes them."""
    msgs = load_messages()
    out: dict[str, str] = {}
    for package, module in (("cola2_msgs", msgs.cola2), ("iauv_msgs", msgs.iauv)):
        for path in sorted((MSG_DIR / package).glob("*.msg")):
            out[f"{package}/{path.stem}"] = getattr(module, path.stem)._md5sum
    return out


def main() -> int:
    """Print the MD5 sum of every message type, one ``type md5`` line each (compare with ``rosmsg md5``)."""
    try:
        for name, md5 in md5sums().items():
            print(f"{name} {md5}")
    except CommandLineError as exc:
        print(str(exc), file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
