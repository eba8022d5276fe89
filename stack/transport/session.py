"""Opening a zenoh session the safe way (DESIGN.md section 12).

Zenoh's own defaults suit a lab network, not a robot: a peer listens on every interface
(`tcp/[::]:0`) and finds others by multicast. Here every session says where it
listens (loopback unless configured otherwise), multicast and gossip scouting are
off, and a session that would listen beyond loopback is refused unless it uses TLS
and authenticates its peers (user/password or mTLS). Access control is zenoh's own,
passed through verbatim from the config (docs/transport.md).
"""

from __future__ import annotations

import ipaddress
import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import zenoh

from stack import config
from stack.errors import UserError

DEFAULT_CONFIG = "default"
_ENDPOINT = re.compile(r"^(tcp|tls|quic|udp)/(\[[0-9a-fA-F:.]+\]|[A-Za-z0-9.\-]+):(\d{1,5})$")
_SECURE_PROTOCOLS = ("tls", "quic")


@dataclass
class TlsConfig:
    root_ca_certificate: str = ""  # CA that signed the other side's certificate
    listen_certificate: str = ""  # this side's certificate when it listens
    listen_private_key: str = ""
    enable_mtls: bool = False  # the listener also checks the connecting side's certificate
    connect_certificate: str = ""  # this side's certificate when it connects (mTLS)
    connect_private_key: str = ""
    verify_name_on_connect: bool = True


@dataclass
class AuthConfig:
    user: str = ""  # who this session is, for the other side's ACL
    password: str = ""
    password_file: str = ""  # or read the password from a file (kept out of configs)
    dictionary_file: str = ""  # a listener's `user:password` lines: who may connect


@dataclass
class TransportConfig:
    mode: Literal["peer", "client", "router"] = "peer"
    listen: list[str] = field(default_factory=lambda: ["tcp/127.0.0.1:17447"])  # policy server
    streams_listen: list[str] = field(default_factory=lambda: ["tcp/127.0.0.1:17448"])  # robot
    multicast_scouting: bool = False
    gossip_scouting: bool = False
    shared_memory: bool = True  # zenoh moves large payloads through shm on one host
    reconnect_period_s: float = 0.2  # first retry after a lost link; doubles up to 2 s
    request_timeout_s: float = 2.0  # a remote policy's deadline per chunk
    tls: TlsConfig = field(default_factory=TlsConfig)
    auth: AuthConfig = field(default_factory=AuthConfig)
    access_control: dict[str, Any] = field(default_factory=dict)  # zenoh's ACL, verbatim

    def __post_init__(self) -> None:
        if not 0.01 <= self.reconnect_period_s <= 60:
            raise ValueError("reconnect_period_s must be in [0.01, 60]")
        if not 0.001 <= self.request_timeout_s <= 600:
            raise ValueError("request_timeout_s must be in [0.001, 600]")


def load_config(name: str = DEFAULT_CONFIG, overrides: list[str] = ()) -> TransportConfig:
    """`configs/transport/<name>.yaml` (or a YAML path), with `--set` style overrides."""
    return config.load(TransportConfig, config.named_config("transport", name), list(overrides))


def check_endpoint(endpoint: str) -> tuple[str, str, int]:
    """`proto/host:port` -> its parts; anything else is one clear error."""
    m = _ENDPOINT.match(endpoint)
    if not m or not 0 <= int(m.group(3)) <= 65535:
        raise UserError(
            f"'{endpoint}' is not a zenoh endpoint: write PROTO/HOST:PORT, "
            f"e.g. tcp/127.0.0.1:17447 or tls/robot.local:17447"
        )
    return m.group(1), m.group(2).strip("[]"), int(m.group(3))


def is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False  # a name: it may resolve anywhere


def check_exposure(cfg: TransportConfig, listen: list[str]) -> None:
    """Refuse to listen beyond loopback without TLS and authentication."""
    for ep in listen:
        proto, host, _ = check_endpoint(ep)
        if is_loopback(host):
            continue
        if proto not in _SECURE_PROTOCOLS:
            raise UserError(
                f"listening on {ep} would expose the bus unencrypted: listen on "
                f"tcp/127.0.0.1 or use tls/ with a secure config (docs/transport.md)"
            )
        if not (cfg.tls.enable_mtls or cfg.auth.dictionary_file):
            raise UserError(
                f"listening on {ep} would let anyone connect: set tls.enable_mtls or "
                f"auth.dictionary_file (see configs/transport/secure.example.yaml)"
            )


def zenoh_config(
    cfg: TransportConfig, listen: list[str] | None = None, connect: list[str] = ()
) -> zenoh.Config:
    """The zenoh config for a session that listens on `listen` (default: the config's)
    and connects to `connect`. A session that only connects listens nowhere."""
    listen = list(cfg.listen if listen is None else listen)
    for ep in [*listen, *connect]:
        check_endpoint(ep)
    check_exposure(cfg, listen)
    period_ms = int(cfg.reconnect_period_s * 1000)
    entries: dict[str, Any] = {
        "mode": cfg.mode,
        "listen/endpoints": listen,
        "connect/endpoints": list(connect),
        "connect/retry": {"period_init_ms": period_ms, "period_max_ms": max(period_ms, 2000),
                          "period_increase_factor": 2},
        "listen/retry": {"period_init_ms": period_ms, "period_max_ms": max(period_ms, 2000),
                         "period_increase_factor": 2},
        "scouting/multicast/enabled": cfg.multicast_scouting,
        "scouting/gossip/enabled": cfg.gossip_scouting,
        "transport/shared_memory/enabled": cfg.shared_memory,
    }
    tls = {k: v for k, v in vars(cfg.tls).items() if v not in ("",)}
    for key in ("root_ca_certificate", "listen_certificate", "listen_private_key",
                "connect_certificate", "connect_private_key"):
        if key in tls:
            _must_exist(tls[key], f"tls.{key}")
    if any(k in tls for k in ("root_ca_certificate", "listen_certificate")):
        entries["transport/link/tls"] = tls
    if cfg.auth.user:
        password = cfg.auth.password
        if cfg.auth.password_file:
            password = _must_exist(cfg.auth.password_file, "auth.password_file").read_text().strip()
        if not password:
            raise UserError(f"auth.user '{cfg.auth.user}' has no password: set auth.password_file")
        entries["transport/auth/usrpwd/user"] = cfg.auth.user
        entries["transport/auth/usrpwd/password"] = password
    if cfg.auth.dictionary_file:
        entries["transport/auth/usrpwd/dictionary_file"] = str(
            _must_exist(cfg.auth.dictionary_file, "auth.dictionary_file")
        )
    if cfg.access_control and listen:
        # The ACL guards what others may do to a listener (where the bus is exposed);
        # a session that only connects would otherwise deny itself its own queries.
        entries["access_control"] = cfg.access_control
    zc = zenoh.Config()
    for key, value in entries.items():
        try:
            zc.insert_json5(key, json.dumps(value))
        except zenoh.ZError as e:
            raise UserError(f"transport config: zenoh rejects '{key}': {_first_line(e)}") from None
    return zc


def open_session(
    cfg: TransportConfig, listen: list[str] | None = None, connect: list[str] = ()
) -> zenoh.Session:
    zc = zenoh_config(cfg, listen, connect)
    try:
        return zenoh.open(zc)
    except zenoh.ZError as e:
        where = ", ".join(listen if listen is not None else cfg.listen) or "nowhere"
        if "Address already in use" in str(e):
            raise UserError(f"{where} is already in use: stop what listens there or "
                            f"choose another port") from None
        raise UserError(f"cannot open a zenoh session listening on {where}: "
                        f"{_first_line(e)}") from None


def _must_exist(path: str, key: str) -> Path:
    p = Path(path).expanduser()
    if not p.is_file():
        raise UserError(f"transport config: {key} '{path}' does not exist: fix the path")
    return p


def _first_line(e: Exception) -> str:
    """zenoh's message without the source locations it appends."""
    text = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
    return text.split(" at /")[0][:300]
