"""The client side of the control protocol, for Python programs (the demo, the bench, tests).

`start_session` / `stop_session` send the control queries and turn an error reply into a
`ControlRefused` carrying the service's ErrorMessage; `query_json` gets every reply of any query.
"""

from __future__ import annotations

import json
import threading
import time
from typing import Any

import zenoh

from kinescore import messages as msg
from kinescore.transport import keys


class ControlRefused(RuntimeError):
    """The service answered a control query with an error reply (see `.message`)."""

    def __init__(self, message: msg.ErrorMessage) -> None:
        super().__init__(f"{message.code}: {message.error}")
        self.message = message


def query_json(
    zsession: zenoh.Session, selector: str, payload: Any = None, timeout_s: float = 10.0
) -> list[tuple[bool, Any]]:
    """Every reply to a query as (ok, decoded JSON); `payload` is sent as JSON when given."""
    body = None if payload is None else json.dumps(payload).encode()
    replies = zsession.get(
        selector, payload=body, encoding=zenoh.Encoding.APPLICATION_JSON if body else None, timeout=timeout_s
    )
    out = []
    for reply in replies:
        ok, err = reply.ok, reply.err
        result = ok if ok is not None else err
        if result is None:  # a reply is either a sample or an error; zenoh's types allow neither
            continue
        out.append((ok is not None, json.loads(result.payload.to_bytes())))
    return out


def _control(zsession: zenoh.Session, key: str, request: dict[str, Any], timeout_s: float) -> Any:
    # A query sent before the service's queryable is known (a session that has just connected, or a
    # service still starting) finds nobody and returns at once with no reply: ask again until the
    # deadline. No reply at all means no service received the request, so asking again is safe.
    deadline = time.monotonic() + timeout_s
    replies = query_json(zsession, key, request, timeout_s)
    while not replies and time.monotonic() < deadline - 0.1:
        time.sleep(0.1)
        replies = query_json(zsession, key, request, max(deadline - time.monotonic(), 0.1))
    if not replies:
        raise TimeoutError(f"no kinescore service answered {key} within {timeout_s} s")
    ok, body = replies[0]
    if not ok:
        raise ControlRefused(msg.ErrorMessage.model_validate(body))
    return body


def start_session(
    zsession: zenoh.Session, timeout_s: float = 10.0, owner: str | None = None, **request: Any
) -> msg.StartReply:
    """Ask the service to start a session (fields of StartRequest); ControlRefused says why not.

    owner: the client's name in a secure deployment (its certificate's CN): the request goes to
    kinescore/control/{owner}/start, the only control key its ACL allows.
    """
    key = keys.CONTROL_START if owner is None else keys.control_key(keys.CONTROL_START_OWNED, owner)
    return msg.StartReply.model_validate(_control(zsession, key, request, timeout_s))


def stop_session(
    zsession: zenoh.Session, session_id: str, timeout_s: float = 10.0, owner: str | None = None
) -> msg.SummaryMessage:
    """Ask the service to finish a session; returns its final summary."""
    key = keys.CONTROL_STOP if owner is None else keys.control_key(keys.CONTROL_STOP_OWNED, owner)
    return msg.SummaryMessage.model_validate(_control(zsession, key, {"session_id": session_id}, timeout_s))


def session_summaries(
    zsession: zenoh.Session, session_id: str = "*", timeout_s: float = 5.0
) -> list[msg.SummaryMessage]:
    """The summaries the service answers for `session_id` (a wildcard asks for all)."""
    selector = keys.SESSION_SUMMARY.format(session_id=session_id)
    return [
        msg.SummaryMessage.model_validate(body) for ok, body in query_json(zsession, selector, None, timeout_s) if ok
    ]


class Inbox:
    """Every JSON message received on a key expression (wildcards welcome), decoded, in order of arrival."""

    def __init__(self, zsession: zenoh.Session, key_expr: str) -> None:
        self.items: list[Any] = []
        self.keys: list[str] = []
        self._lock = threading.Lock()
        self.subscriber = zsession.declare_subscriber(key_expr, self._on_sample)

    def _on_sample(self, sample: zenoh.Sample) -> None:
        item = json.loads(sample.payload.to_bytes())
        with self._lock:
            self.items.append(item)
            self.keys.append(str(sample.key_expr))

    def wait_for(self, count: int, timeout_s: float) -> bool:
        """Whether `count` messages have arrived within `timeout_s`."""
        deadline = time.monotonic() + timeout_s
        while len(self.items) < count and time.monotonic() < deadline:
            time.sleep(0.01)
        return len(self.items) >= count
