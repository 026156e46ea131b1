"""A secure deployment of the service: who may connect (mTLS certificates) and what each may do (Zenoh ACL).

A deployment directory holds a test CA, a certificate per program, `deployment.json` (each client's
name, role, and the sensors or owners it is bound to) and the Zenoh configurations made from it:
`service.json5` for `kinescore serve --secure DIR` (router, TLS listener with client certificates
required, ACL with default deny) and `clients/NAME.json5` for each client (client mode, its
certificate). `kinescore certs DIR --game NAME:SENSOR ...` writes one (docs/security.md).

Zenoh does not tell a queryable who asked, so identity travels in key expressions that the ACL ties
to the certificate's common name (CN): a game named `g1` may only query `kinescore/control/g1/*`, so
the service reads the owner from the key; the sessions it starts are named `g1.<hex>`, and `g1` may
only subscribe to and query `kinescore/session/g1.$*/...`. Names are one key chunk without `.`, so
that no owner's prefix is another's.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from kinescore.transport import keys

Role = Literal["sensor", "game", "therapist", "admin"]
ROLES: tuple[Role, ...] = ("sensor", "game", "therapist", "admin")
SERVICE_NAME = "kinescore-service"
DEPLOYMENT_FILE = "deployment.json"
SERVICE_CONFIG = "service.json5"
WORKER_CONFIG = "worker.json5"  # `serve --workers N --secure DIR`: each worker's connection to the router
DEFAULT_PORT = 7447
CERT_DAYS = 365
_NAME = re.compile(r"[A-Za-z0-9_\-]{1,32}")


def check_name(value: object, what: str = "name") -> str:
    """A client or owner name: one key chunk without '.', so `NAME.` never prefixes another name."""
    if not isinstance(value, str) or not _NAME.fullmatch(value):
        raise ValueError(f"{what} {value!r} is not a valid name: use 1-32 letters, digits, '_' or '-'")
    return value


@dataclass(frozen=True)
class Client:
    """One program holding a certificate: its CN (`name`), role, and what it is bound to.

    sensors: a game's sensors (it may start sessions on these only); a sensor's own id is its name.
    owners: the games whose session summaries a therapist may read.
    """

    name: str
    role: Role
    sensors: tuple[str, ...] = ()
    owners: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        check_name(self.name, f"{self.role} name")
        if self.role not in ROLES:
            raise ValueError(f"role {self.role!r} is not one of {', '.join(ROLES)}")
        for sensor in self.sensors:
            keys.check_id(sensor, f"sensor of {self.name}")
        for owner in self.owners:
            check_name(owner, f"patient (game) of {self.name}")


@dataclass(frozen=True)
class Deployment:
    clients: tuple[Client, ...]
    host: str = "127.0.0.1"
    port: int = DEFAULT_PORT
    by_name: dict[str, Client] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        names: dict[str, Client] = {}
        for client in self.clients:
            if client.name in names or client.name == SERVICE_NAME:
                raise ValueError(f"name {client.name!r} is used twice (the service's CN is {SERVICE_NAME})")
            names[client.name] = client
        object.__setattr__(self, "by_name", names)

    def to_json(self) -> dict[str, Any]:
        return {
            "host": self.host,
            "port": self.port,
            "clients": [
                {"name": c.name, "role": c.role, "sensors": list(c.sensors), "owners": list(c.owners)}
                for c in self.clients
            ],
        }

    @classmethod
    def from_json(cls, data: Any, source: str) -> Deployment:
        try:
            return cls(
                clients=tuple(
                    Client(
                        name=item["name"],
                        role=item["role"],
                        sensors=tuple(item.get("sensors", ())),
                        owners=tuple(item.get("owners", ())),
                    )
                    for item in data["clients"]
                ),
                host=str(data.get("host", "127.0.0.1")),
                port=int(data.get("port", DEFAULT_PORT)),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"{source}: not a kinescore deployment ({type(exc).__name__}: {exc})") from None


def load_deployment(directory: str | Path) -> Deployment:
    path = Path(directory) / DEPLOYMENT_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(
            f"{path}: cannot read the deployment ({exc}); `kinescore certs {directory}` writes one"
        ) from None
    return Deployment.from_json(data, str(path))


# ------------------------------------------------------------------------------------------- ACL


# Every message kind the ACL knows.
_EVERY_MESSAGE = ["put", "delete", "declare_subscriber", "query", "declare_queryable", "reply", "liveliness_token"]
_EVERY_MESSAGE += ["liveliness_query", "declare_liveliness_subscriber"]


def _session_keys(owner: str) -> str:
    """Every key of `owner`'s sessions: their ids are `owner.<something>` (one chunk)."""
    return f"{keys.ROOT}/session/{owner}.$*"


def role_rules(client: Client) -> list[tuple[str, list[str], list[str]]]:
    """(flow, messages, key expressions) the client may use; everything else is denied.

    Flows are the service's view: ingress is what the client sends, egress what it receives.
    """
    name = client.name
    if client.role == "admin":  # everything under kinescore/ but answering queries (the service's part)
        everything = [m for m in _EVERY_MESSAGE if m != "reply"]
        return [("ingress", everything, [f"{keys.ROOT}/**"]), ("egress", _EVERY_MESSAGE, [f"{keys.ROOT}/**"])]
    if client.role == "sensor":
        # The service's subscription declared to the sensor: a client sends a put only where it knows of one.
        return [("ingress", ["put"], [keys.sensor_key(name)]), ("egress", ["declare_subscriber"], [keys.ALL_SENSORS])]
    if client.role == "game":
        own = _session_keys(name)
        control = [keys.control_key(keys.CONTROL_START_OWNED, name), keys.control_key(keys.CONTROL_STOP_OWNED, name)]
        readable = [*control, keys.PROFILES, f"{own}/summary"]
        return [
            ("ingress", ["query"], readable),
            ("egress", ["reply"], readable),
            ("ingress", ["declare_subscriber"], [f"{own}/**"]),
            ("egress", ["put"], [f"{own}/**"]),
            ("ingress", ["declare_liveliness_subscriber", "liveliness_query"], [own]),
            ("egress", ["liveliness_token"], [own]),
        ]
    # therapist: the summaries of its patients' sessions, and the profiles
    summaries = [keys.PROFILES] + [f"{_session_keys(owner)}/summary" for owner in client.owners]
    return [("ingress", ["query"], summaries), ("egress", ["reply"], summaries)]


# The service's own certificate on a link into the router: a worker of `serve --workers N --secure`.
# A worker is the service split over processes (it declares the control queryables and answers them,
# subscribes to the sensors, publishes every session's keys, holds a worker token, puts and reads
# checkpoints, hands starts to other workers), so it may do all of that under kinescore/ in both
# directions; only the holder of the service's key can be one.
WORKER_RULES: list[tuple[str, list[str], list[str]]] = [
    (flow, _EVERY_MESSAGE, [f"{keys.ROOT}/**"]) for flow in ("ingress", "egress")
]


def access_control(deployment: Deployment) -> dict[str, Any]:
    """The Zenoh `access_control` section: default deny, one subject and one policy per client, and the
    service's own certificate (its workers) with a worker's rights."""
    rules, subjects, policies = [], [], []
    granted = [(client.name, role_rules(client)) for client in deployment.clients] + [(SERVICE_NAME, WORKER_RULES)]
    for name, allowed in granted:
        subjects.append({"id": f"cn-{name}", "cert_common_names": [name]})
        rule_ids = []
        for index, (flow, messages, key_exprs) in enumerate(allowed):
            rule_id = f"{name}-{index}"
            rules.append(
                {"id": rule_id, "messages": messages, "flows": [flow], "permission": "allow", "key_exprs": key_exprs}
            )
            rule_ids.append(rule_id)
        policies.append({"id": f"policy-{name}", "rules": rule_ids, "subjects": [f"cn-{name}"]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies}


def _zenoh_config(mode: str, endpoints: dict[str, list[str]], directory: Path, tls: dict[str, Any]) -> dict[str, Any]:
    """A Zenoh configuration with TLS (the deployment's CA) and no scouting: peers are named, not found."""
    return {
        "mode": mode,
        **{which: {"endpoints": listed} for which, listed in endpoints.items()},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "transport": {"link": {"tls": {"root_ca_certificate": str(directory / "ca.pem"), **tls}}},
    }


def service_config(deployment: Deployment, directory: Path, listen: Sequence[str] = ()) -> dict[str, Any]:
    """The service's Zenoh configuration: a router with a TLS listener that requires client certificates."""
    tls = {
        "listen_private_key": str(directory / f"{SERVICE_NAME}.key"),
        "listen_certificate": str(directory / f"{SERVICE_NAME}.pem"),
        "enable_mtls": True,
        "close_link_on_expiration": True,
    }
    listen = list(listen) or [f"tls/{deployment.host}:{deployment.port}"]
    config = _zenoh_config("router", {"listen": listen}, directory, tls)
    config["access_control"] = access_control(deployment)
    return config


def client_config(deployment: Deployment, directory: Path, name: str, endpoint: str | None = None) -> dict[str, Any]:
    """A client's Zenoh configuration: client mode, its certificate, the service's TLS endpoint."""
    tls = {
        "connect_private_key": str(directory / "clients" / f"{name}.key"),
        "connect_certificate": str(directory / "clients" / f"{name}.pem"),
        "enable_mtls": True,  # a connecting side sends its certificate only with this
        "verify_name_on_connect": True,
    }
    connect = [endpoint or f"tls/{deployment.host}:{deployment.port}"]
    return _zenoh_config("client", {"connect": connect}, directory, tls)


def worker_config(directory: Path, endpoint: str) -> dict[str, Any]:
    """A worker's Zenoh configuration: client mode, the service's own certificate, the router's endpoint."""
    tls = {
        "connect_private_key": str(directory / f"{SERVICE_NAME}.key"),
        "connect_certificate": str(directory / f"{SERVICE_NAME}.pem"),
        "enable_mtls": True,
        "verify_name_on_connect": True,
    }
    return _zenoh_config("client", {"connect": [endpoint]}, directory, tls)


# ----------------------------------------------------------------------------------- certificates


def _openssl(*args: str) -> None:
    if shutil.which("openssl") is None:
        raise OSError("making certificates needs the openssl command (apt-get install openssl)")
    done = subprocess.run(["openssl", *args], capture_output=True, text=True)
    if done.returncode != 0:
        raise OSError(f"openssl {args[0]} failed: {done.stderr.strip().splitlines()[-1:]}")


def _leaf(directory: Path, stem: Path, common_name: str, alt_names: Sequence[str], days: int) -> None:
    """An EC P-256 key and a certificate for `common_name` signed by the CA in `directory`."""
    key, csr, pem, ext = (stem.with_suffix(s) for s in (".key", ".csr", ".pem", ".ext"))
    ext.write_text(
        "basicConstraints=critical,CA:FALSE\nkeyUsage=critical,digitalSignature,keyEncipherment\n"
        f"extendedKeyUsage=serverAuth,clientAuth\nsubjectAltName={','.join(alt_names)}\n"
    )
    _openssl("genpkey", "-algorithm", "EC", "-pkeyopt", "ec_paramgen_curve:P-256", "-out", str(key))
    _openssl("req", "-new", "-key", str(key), "-subj", f"/CN={common_name}", "-out", str(csr))
    _openssl(
        "x509", "-req", "-in", str(csr), "-CA", str(directory / "ca.pem"), "-CAkey", str(directory / "ca.key"),
        "-CAcreateserial", "-days", str(days), "-sha256", "-extfile", str(ext), "-out", str(pem),
    )  # fmt: skip
    csr.unlink()
    ext.unlink()
    key.chmod(0o600)


def make_deployment(
    directory: str | Path, deployment: Deployment, days: int = CERT_DAYS, hostnames: Sequence[str] = ()
) -> Path:
    """A test CA, the service's and every client's certificate, deployment.json and the Zenoh configs."""
    directory = Path(directory).resolve()
    (directory / "clients").mkdir(parents=True, exist_ok=True)
    if not (directory / "ca.pem").exists():
        _openssl(
            "req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:P-256", "-nodes", "-sha256",
            "-keyout", str(directory / "ca.key"), "-out", str(directory / "ca.pem"), "-days", str(days),
            "-subj", "/CN=kinescore test CA", "-addext", "basicConstraints=critical,CA:TRUE",
            "-addext", "keyUsage=critical,keyCertSign,cRLSign",
        )  # fmt: skip
        (directory / "ca.key").chmod(0o600)
    alt = ["DNS:localhost", "IP:127.0.0.1", *(_alt_name(h) for h in (deployment.host, *hostnames))]
    _leaf(directory, directory / SERVICE_NAME, SERVICE_NAME, list(dict.fromkeys(alt)), days)
    for client in deployment.clients:
        _leaf(directory, directory / "clients" / client.name, client.name, [f"DNS:{client.name}"], days)
        config = client_config(deployment, directory, client.name)
        (directory / "clients" / f"{client.name}.json5").write_text(json.dumps(config, indent=2) + "\n")
    (directory / DEPLOYMENT_FILE).write_text(json.dumps(deployment.to_json(), indent=2) + "\n")
    (directory / SERVICE_CONFIG).write_text(json.dumps(service_config(deployment, directory), indent=2) + "\n")
    worker = worker_config(directory, f"tls/{deployment.host}:{deployment.port}")
    (directory / WORKER_CONFIG).write_text(json.dumps(worker, indent=2) + "\n")
    return directory


def _alt_name(host: str) -> str:
    return f"IP:{host}" if re.fullmatch(r"[0-9.]+|[0-9a-fA-F:]+", host) else f"DNS:{host}"
