"""Security: safe defaults, and the documented secure config (configs/transport/
secure.example.yaml) doing what it says: unauthenticated clients refused (mTLS and
user/password), only the executor may query the policy and publish commands."""

from __future__ import annotations

import dataclasses
import datetime
import ipaddress
import json
import time

import numpy as np
import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID
from toy_policy import ToyPolicy, observation

from stack.errors import UserError
from stack.transport.client import connect_policy
from stack.transport.server import serve_policy
from stack.transport.session import (
    AuthConfig,
    TlsConfig,
    TransportConfig,
    load_config,
    open_session,
    zenoh_config,
)
from stack.transport.streams import RobotStreams, RobotWatcher

# -- certificates, made here for each test run -------------------------------------------


def _name(cn: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, cn)])


def _write(path, key, cert):
    path.with_suffix(".key").write_bytes(key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
        serialization.NoEncryption()))
    path.with_suffix(".pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))


def _make_ca(d, cn):
    key = ec.generate_private_key(ec.SECP256R1())
    now = datetime.datetime.now(datetime.UTC)
    cert = (
        x509.CertificateBuilder().subject_name(_name(cn)).issuer_name(_name(cn))
        .public_key(key.public_key()).serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(days=1))
        .not_valid_after(now + datetime.timedelta(days=2))
        .add_extension(x509.BasicConstraints(ca=True, path_length=None), critical=True)
        .add_extension(x509.KeyUsage(True, False, False, False, False, True, True, False, False),
                       critical=True)
        .sign(key, hashes.SHA256())
    )
    _write(d / cn, key, cert)
    return key, cert


def _make_leaf(d, ca, cn):
    ca_key, ca_cert = ca
    key = ec.generate_private_key(ec.SECP256R1())
    now = datetime.datetime.now(datetime.UTC)
    cert = (
        x509.CertificateBuilder().subject_name(_name(cn)).issuer_name(ca_cert.subject)
        .public_key(key.public_key()).serial_number(x509.random_serial_number())
        .not_valid_before(now - datetime.timedelta(days=1))
        .not_valid_after(now + datetime.timedelta(days=2))
        .add_extension(x509.SubjectAlternativeName(
            [x509.DNSName("localhost"), x509.IPAddress(ipaddress.ip_address("127.0.0.1"))]),
            critical=False)
        .add_extension(x509.ExtendedKeyUsage(
            [ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    _write(d / cn, key, cert)


@pytest.fixture(scope="module")
def pki(tmp_path_factory):
    d = tmp_path_factory.mktemp("pki")
    ca = _make_ca(d, "ca")
    for cn in ("policy-host", "executor", "viewer"):
        _make_leaf(d, ca, cn)
    _make_leaf(d, _make_ca(d, "rogue-ca"), "intruder")
    (d / "users.txt").write_text("executor:exec-secret\nviewer:view-secret\n")
    for user, pw in (("executor", "exec-secret"), ("viewer", "view-secret"),
                     ("liar", "wrong")):
        (d / f"{user}.pw").write_text(pw + "\n")
    return d


def secure(pki, *, cert: str | None, listen_cert: str = "policy-host", password_user=None,
           dictionary=False, tls=True) -> TransportConfig:
    """The shipped secure example, with this run's certificates and files."""
    cfg = load_config("secure.example")
    t = TlsConfig(
        root_ca_certificate=str(pki / "ca.pem"),
        listen_certificate=str(pki / f"{listen_cert}.pem"),
        listen_private_key=str(pki / f"{listen_cert}.key"),
        enable_mtls=True,
        connect_certificate=str(pki / f"{cert}.pem") if cert else "",
        connect_private_key=str(pki / f"{cert}.key") if cert else "",
    ) if tls else TlsConfig()
    a = AuthConfig(
        user="executor" if password_user == "liar" else (password_user or ""),
        password_file=str(pki / f"{password_user}.pw") if password_user else "",
        dictionary_file=str(pki / "users.txt") if dictionary else "",
    )
    return dataclasses.replace(cfg, tls=t, auth=a)


def tls_endpoint(endpoint: str) -> str:
    return endpoint.replace("tcp/", "tls/")


# -- safe defaults ----------------------------------------------------------------------


def test_defaults_listen_on_loopback_without_scouting():
    cfg = load_config()
    zc = zenoh_config(cfg)
    assert json.loads(zc.get_json("listen/endpoints")) == ["tcp/127.0.0.1:17447"]
    assert json.loads(zc.get_json("scouting/multicast/enabled")) is False
    assert json.loads(zc.get_json("scouting/gossip/enabled")) is False
    client = zenoh_config(cfg, listen=[], connect=["tcp/127.0.0.1:1"])
    assert json.loads(client.get_json("listen/endpoints")) == []  # a client listens nowhere


@pytest.mark.parametrize("listen", ["tcp/0.0.0.0:17447", "tcp/192.168.1.5:17447",
                                    "tcp/robot.lan:17447", "udp/0.0.0.0:17447"])
def test_plain_exposure_is_refused(listen):
    with pytest.raises(UserError, match="unencrypted"):
        zenoh_config(load_config(), listen=[listen])


def test_tls_without_authentication_is_refused(pki):
    cfg = dataclasses.replace(secure(pki, cert=None), tls=dataclasses.replace(
        secure(pki, cert=None).tls, enable_mtls=False))
    with pytest.raises(UserError, match="anyone connect"):
        zenoh_config(cfg, listen=["tls/0.0.0.0:17447"])
    # with mTLS it is allowed (the zenoh config is built; nothing is opened here)
    zenoh_config(secure(pki, cert=None), listen=["tls/0.0.0.0:17447"])


def test_missing_certificate_and_bad_config_are_one_line(pki, tmp_path):
    cfg = dataclasses.replace(secure(pki, cert=None), tls=dataclasses.replace(
        secure(pki, cert=None).tls, listen_certificate=str(tmp_path / "nope.pem")))
    with pytest.raises(UserError, match="tls.listen_certificate .* does not exist"):
        zenoh_config(cfg, listen=["tls/127.0.0.1:1"])
    bad = dataclasses.replace(load_config(), access_control={"enabled": True, "bogus": 1})
    with pytest.raises(UserError, match="zenoh rejects 'access_control'"):
        zenoh_config(bad)
    with pytest.raises(UserError, match="unknown key 'listn'"):
        load_config("default", ["listn=[]"])


# -- mTLS -------------------------------------------------------------------------------


def test_mtls_lets_the_executor_in_and_refuses_others(pki, endpoint):
    ep = tls_endpoint(endpoint)
    with serve_policy(ToyPolicy(), ep, "toy", secure(pki, cert=None)):
        with connect_policy(f"zenoh:{ep}/toy", 2.0, secure(pki, cert="executor")) as remote:
            obs = observation()
            assert remote.infer(obs, seed=1)["actions"].tobytes() == \
                ToyPolicy().infer(obs, seed=1)["actions"].tobytes()
        for who in (None, "intruder"):  # no certificate; one from another CA
            with pytest.raises(UserError, match="nothing accepted the connection"):
                connect_policy(f"zenoh:{ep}/toy", 0.5, secure(pki, cert=who))
        plain = load_config()  # not even TLS
        with pytest.raises(UserError, match="no policy .*answers"):
            connect_policy(f"zenoh:{endpoint}", 0.5, plain)


def test_acl_lets_only_the_executor_query_the_policy(pki, endpoint):
    ep = tls_endpoint(endpoint)
    with serve_policy(ToyPolicy(), ep, "toy", secure(pki, cert=None)) as server:
        # The viewer holds a valid certificate, so it connects, but may not query.
        with pytest.raises(UserError, match="no policy 'toy' answers"):
            connect_policy(f"zenoh:{ep}/toy", 0.5, secure(pki, cert="viewer"))
        assert server.stats["served"] == 0


# -- user/password ----------------------------------------------------------------------


def test_password_is_required_and_checked(pki, endpoint):
    server_cfg = secure(pki, cert=None, dictionary=True, tls=False)
    with serve_policy(ToyPolicy(), endpoint, "toy", server_cfg):
        for who in (None, "liar"):  # no credentials; the executor's name, a wrong password
            with pytest.raises(UserError, match="nothing accepted the connection"):
                connect_policy(f"zenoh:{endpoint}/toy", 0.5,
                               secure(pki, cert=None, password_user=who, tls=False))
        with pytest.raises(UserError, match="no policy 'toy' answers"):  # known, not allowed
            connect_policy(f"zenoh:{endpoint}/toy", 0.5,
                           secure(pki, cert=None, password_user="viewer", tls=False))
        ok = secure(pki, cert=None, password_user="executor", tls=False)
        with connect_policy(f"zenoh:{endpoint}/toy", 2.0, ok) as remote:
            assert remote.infer(observation())["actions"].shape == (9, 14)


# -- commands: only the executor --------------------------------------------------------


def test_only_the_executor_publishes_commands(pki, endpoint):
    ep = tls_endpoint(endpoint)
    robot_node = open_session(secure(pki, cert=None), listen=[ep])
    commands = RobotWatcher(robot_node, "aloha")
    try:
        executor = open_session(secure(pki, cert="executor"), listen=[], connect=[ep])
        viewer = open_session(secure(pki, cert="viewer"), listen=[], connect=[ep])
        watched = RobotWatcher(viewer, "aloha")
        time.sleep(0.5)  # let declarations cross the links
        RobotStreams(viewer, "aloha").publish_command(1, 0.02, np.full(14, 9.0))
        RobotStreams(executor, "aloha").publish_command(2, 0.04, np.zeros(14))
        robot_streams = RobotStreams(robot_node, "aloha")
        from robots.aloha.interface import Observation
        robot_streams.publish_state(Observation(0.04, np.ones(14), np.zeros(14)))
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and not (
                commands.received["cmd"] and watched.received["state"]):
            time.sleep(0.05)
        time.sleep(0.3)  # a late viewer command would arrive by now
        assert commands.received["cmd"] == 1
        assert commands.latest["cmd"]["step"] == 2  # the executor's, never the viewer's
        assert watched.received["state"] == 1  # the viewer may watch
        executor.close()
        viewer.close()
    finally:
        robot_node.close()


def test_a_port_in_use_is_one_clear_line(endpoint):
    with open_session(load_config(), listen=[endpoint]), \
            pytest.raises(UserError, match="already in use: stop what listens there"):
        open_session(load_config(), listen=[endpoint])
