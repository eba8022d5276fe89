"""The key space (DESIGN.md section 12). One place spells every key.

    aloha/{robot_id}/state                 joint positions and velocities
    aloha/{robot_id}/cams/{cam}/rgb        uint8 H x W x 3
    aloha/{robot_id}/cams/{cam}/depth      float32 H x W, metres
    aloha/{robot_id}/health                sensor health, z_mod, link
    aloha/{robot_id}/cmd                   what the executor sent (only it may publish)
    policy/{name}/infer                    queryable: observation -> chunk
    policy/{name}/meta                     queryable: the served policy's description
    policy/{name}/alive                    liveliness token while a server runs
"""

from __future__ import annotations

import re

_NAME = re.compile(r"^[A-Za-z0-9_.\-]{1,64}$")


def is_name(name: object) -> bool:
    """A single key chunk: no '/', no wildcards or other key-expression syntax."""
    return isinstance(name, str) and _NAME.match(name) is not None


def check_name(name: str, what: str = "name") -> str:
    if not is_name(name):
        raise ValueError(
            f"{what} '{name}' cannot be used in a key: use 1-64 letters, digits, '_', '-' or '.'"
        )
    return name


def robot(robot_id: str, stream: str) -> str:
    return f"aloha/{check_name(robot_id, 'robot id')}/{stream}"


def state(robot_id: str) -> str:
    return robot(robot_id, "state")


def camera(robot_id: str, cam: str, kind: str) -> str:
    if kind not in ("rgb", "depth"):
        raise ValueError(f"camera stream kind must be rgb or depth, got '{kind}'")
    return robot(robot_id, f"cams/{check_name(cam, 'camera')}/{kind}")


def health(robot_id: str) -> str:
    return robot(robot_id, "health")


def command(robot_id: str) -> str:
    return robot(robot_id, "cmd")


def policy_infer(name: str) -> str:
    return f"policy/{check_name(name, 'policy name')}/infer"


def policy_meta(name: str) -> str:
    return f"policy/{check_name(name, 'policy name')}/meta"


def policy_alive(name: str) -> str:
    return f"policy/{check_name(name, 'policy name')}/alive"


ALL_POLICY_METAS = "policy/*/meta"
