"""The kinescore service on a Zenoh session: sensor frames in, live scores out, many sessions at once.

Sensor frames wait in a Zenoh FIFO channel (in Rust: a frame arriving needs no Python and no GIL). One
frame thread takes them out in arrival order, runs each through its sensor's sessions and puts the
results itself, so that each Session sees its frames in order and on one thread (a lock per session
also guards the summary queryable and control). After a frame it polls the channel for a short while
before it sleeps: at load the next frame is already there or comes within that time, and the thread
never pays the wake-up of a sleeping CPU, which on a virtual machine costs more than the frame's work.
Not a pool, nor more threads, nor a publisher thread: the GIL hand-overs between them cost more than
what they spread (docs/protocol.md, "Latency and load", has what each layout sustained).
Sessions do not depend on any client: they live until
their set is complete, a stop request, or the service's shutdown, and each finished session is
published, kept for late summary queries and appended to a JSONL log.

One module of ~470 lines, one class: control, frames, queries and the log all read and write the same
state under the same lock (the running sessions, sessions by sensor and frame thread, finished
summaries); split into modules, each part would reach into the others' dicts.
"""

from __future__ import annotations

import logging
import os
import threading
import time
import uuid
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import zenoh

from kinescore import messages as msg
from kinescore.filter.cekf import warm_up as warm_up_filter
from kinescore.sensors.frame import RecordingError
from kinescore.session import Session
from kinescore.transport import keys
from kinescore.transport.config import FRAME_THREADS

log = logging.getLogger("kinescore.serve")
JSON = zenoh.Encoding.APPLICATION_JSON
BLOCK = zenoh.CongestionControl.BLOCK
STATUS_HEARTBEAT_S = 1.0
FRAME_QUEUE = 8192  # sensor frames Zenoh holds for each frame thread; when full, Zenoh pushes back (no loss)
FINISHED_KEPT = 1000  # finished sessions whose summary stays queryable
BEHIND_WARNING_S = 3.0  # a session this far behind its sensor's clock gets a warning in the log
# A frame thread polls its channel this long after a frame before it blocks (at most this much CPU per
# frame; at 50 sessions × 30 Hz a frame comes every 0.7 ms, so a loaded service never sleeps).
POLL_S = 0.002


@dataclass(eq=False)
class _Live:
    """One running session and everything the service keeps for it."""

    session: Session
    sensor_id: str
    publishers: dict[str, zenoh.Publisher]
    token: zenoh.LivelinessToken
    lock: threading.Lock = field(default_factory=threading.Lock)  # guards `session`
    finished: bool = False
    clock: tuple[float, float] | None = None  # (sensor time, monotonic time) of its first frame
    behind: bool = False  # warned that it runs behind its sensor
    last_frame_sent: float = -float("inf")
    last_status: tuple[Any, ...] = ()
    last_status_sent: float = -float("inf")

    @property
    def session_id(self) -> str:
        return self.session.session_id


class Service:
    """Runs Sessions on frames from `kinescore/sensor/*/skeleton` and publishes their results on `zsession`.

    frame_rate_hz: frame results per second and session (None: every frame).
    log_path: JSONL file each finished session's summary is appended to (None: no log).
    """

    def __init__(
        self,
        zsession: zenoh.Session,
        *,
        frame_rate_hz: float | None = None,
        log_path: str | Path | None = None,
        frame_threads: int = FRAME_THREADS,
    ) -> None:
        if frame_rate_hz is not None and not frame_rate_hz > 0:
            raise ValueError(f"frame rate must be positive (Hz), got {frame_rate_hz}")
        if frame_threads < 1:
            raise ValueError(f"frame_threads must be at least 1, got {frame_threads}")
        warm_up_filter()  # before any frame: the first frames of the first sessions must not wait for a compiler
        self.zsession = zsession
        self.frame_interval = 0.0 if frame_rate_hz is None else 1.0 / frame_rate_hz
        self.log_path = Path(log_path) if log_path is not None else None
        self._lock = threading.RLock()  # guards the dicts below
        self._running: dict[str, _Live] = {}
        self._by_sensor: dict[str, list[_Live]] = {}
        self._thread_of_sensor: dict[str, int] = {}  # which frame thread runs a sensor's sessions
        self._finished: OrderedDict[str, msg.SummaryMessage] = OrderedDict()
        self._log_lock = threading.Lock()
        self._control = ThreadPoolExecutor(max_workers=1, thread_name_prefix="kinescore-control")
        self._closed = False
        self._drain_deadline = float("inf")
        self._rejected_logged: dict[str, float] = {}
        # The frame threads stop at this key (on the subscription, local to this Zenoh session, no sensor's):
        # a subscriber cannot be undeclared while a thread waits in its recv().
        self._stop_key = keys.sensor_key(f"stop-{uuid.uuid4().hex}")
        self._frame_threads = []
        for index in range(frame_threads):
            subscriber = zsession.declare_subscriber(keys.ALL_SENSORS, zenoh.handlers.FifoChannel(FRAME_QUEUE))
            thread = threading.Thread(
                target=self._receive_frames, args=(index, subscriber), name=f"kinescore-frames-{index}", daemon=True
            )
            thread.start()
            self._frame_threads.append((subscriber, thread))
        self._queryables = [
            zsession.declare_queryable(keys.ALL_SUMMARIES, self._on_summary_query),
            zsession.declare_queryable(keys.PROFILES, self._on_profiles_query),
            zsession.declare_queryable(keys.CONTROL_START, self._defer(self._on_start_query)),
            zsession.declare_queryable(keys.CONTROL_STOP, self._defer(self._on_stop_query)),
        ]

    # ------------------------------------------------------------------------------------- control

    def start_session(self, request: msg.StartRequest) -> msg.StartReply:
        """Create and register a session; ControlError saying why when the request cannot be honoured."""
        sensor_id = self._check_ids(request)
        exercise = msg.check_exercise(request.exercise)
        session_id = request.session_id or uuid.uuid4().hex
        self._check_free(session_id)
        try:
            session = Session(exercise, height_m=request.height_m, session_id=session_id, overrides=request.overrides)
        except ValueError as exc:
            raise msg.ControlError("bad_profile", f"exercise {exercise!r} with set={request.overrides}: {exc}") from None
        # BLOCK everywhere: with DROP, Zenoh drops a message after waiting 1 ms for a full queue, which a busy
        # machine does; a link blocked for 5 s (Zenoh default) is closed, so a stuck client cannot stall us.
        publishers = {
            name: self.zsession.declare_publisher(
                keys.session_key(template, session_id),
                encoding=JSON,
                congestion_control=BLOCK,
                express=True,
            )
            for name, template in (
                ("frame", keys.SESSION_FRAME),
                ("rep", keys.SESSION_REP),
                ("event", keys.SESSION_EVENT),
                ("status", keys.SESSION_STATUS),
            )
        }
        token = self.zsession.liveliness().declare_token(keys.session_key(keys.SESSION_LIVELINESS, session_id))
        live = _Live(session=session, sensor_id=sensor_id, publishers=publishers, token=token)
        try:
            with self._lock:
                self._check_free(session_id)  # again: shutdown or the same id may have come meanwhile
                self._running[session_id] = live
                self._by_sensor.setdefault(live.sensor_id, []).append(live)
                if live.sensor_id not in self._thread_of_sensor:  # the frame thread with the fewest sensors
                    load = [0] * len(self._frame_threads)
                    for index in self._thread_of_sensor.values():
                        load[index] += 1
                    self._thread_of_sensor[live.sensor_id] = load.index(min(load))
        except msg.ControlError:
            self._undeclare(live)  # outside the lock: Zenoh is never called with it held (its threads take it)
            raise
        with live.lock:
            self._publish_status(live, force=True)
        log.info("session %s started: %s on sensor %s", session_id, exercise, live.sensor_id)
        return msg.StartReply(session_id=session_id, sensor_id=live.sensor_id, exercise=exercise)

    def _check_free(self, session_id: str) -> None:
        with self._lock:
            if self._closed:
                raise msg.ControlError("internal", "the service is shutting down")
            if session_id in self._running or session_id in self._finished:
                raise msg.ControlError(
                    "session_exists", f"session_id {session_id!r} is already in use; leave it out to get a fresh one"
                )

    @staticmethod
    def _undeclare(live: _Live) -> None:
        live.token.undeclare()
        for publisher in live.publishers.values():
            publisher.undeclare()

    @staticmethod
    def _check_ids(request: msg.StartRequest) -> str:
        try:
            if request.session_id is not None:
                keys.check_id(request.session_id, "session_id")
            return keys.check_id(request.sensor_id, "sensor_id")
        except ValueError as exc:
            raise msg.ControlError("bad_request", str(exc)) from None

    def stop_session(self, session_id: str) -> msg.SummaryMessage:
        """Finish a running session (or return a finished one's summary); ControlError if unknown."""
        with self._lock:
            live = self._running.get(session_id)
            finished = self._finished.get(session_id)
        if live is not None:
            with live.lock:
                return self._finalise(live, reason="stopped")
        if finished is not None:
            return finished
        raise msg.ControlError("unknown_session", f"no session {session_id!r} on this service")

    def sessions(self) -> list[str]:
        with self._lock:
            return list(self._running)

    def close(self, drain_s: float = 0.5) -> list[msg.SummaryMessage]:
        """Stop taking frames, let queued ones through (up to drain_s), finish every session. Idempotent."""
        with self._lock:
            if self._closed:
                return []
            self._closed = True
            running = list(self._running.values())
        # Frames already queued go through (the stop key queues behind them), for at most drain_s.
        self._drain_deadline = time.monotonic() + drain_s
        self.zsession.put(self._stop_key, b"", allowed_destination=zenoh.Locality.SESSION_LOCAL)
        for subscriber, thread in self._frame_threads:
            thread.join(max(0.0, self._drain_deadline - time.monotonic()) + 1.0)
            if not thread.is_alive():
                subscriber.undeclare()
        summaries = []
        for live in running:
            with live.lock:
                summaries.append(self._finalise(live, reason="shutdown"))
        for queryable in self._queryables:
            queryable.undeclare()
        self._control.shutdown(wait=False, cancel_futures=True)
        return summaries

    # -------------------------------------------------------------------------------- frames in

    def _receive_frames(self, index: int, subscriber: zenoh.Subscriber) -> None:
        """Frame thread `index`: every frame of its sensors, in arrival order, through their sessions.

        With more than one frame thread (`frame_threads`), every thread sees every frame and keeps those
        of the sensors it was given, so that a session's frames stay on one thread, in order.
        """
        thread_of_sensor = self._thread_of_sensor
        try_recv, poll_s = subscriber.try_recv, POLL_S
        while True:
            try:
                sample = try_recv()
                if sample is None:
                    until = time.perf_counter() + poll_s
                    # try_recv lets go of the GIL, so control and queries get it within the switch interval.
                    # No sleep(0) or other system call in this loop: entering the kernel thousands of
                    # times between frames made the next frames ~40 % slower (caches and predictors).
                    while sample is None and time.perf_counter() < until:
                        sample = try_recv()
                if sample is None:
                    sample = subscriber.recv()  # waits in Rust, without the GIL
            except Exception:  # the channel closed with the Zenoh session
                return
            key = str(sample.key_expr)
            if key == self._stop_key or time.monotonic() > self._drain_deadline:
                return
            sensor_id = keys.chunk(key, 2)
            if thread_of_sensor.get(sensor_id) != index:
                continue
            with self._lock:
                targets = self._by_sensor.get(sensor_id)
                if not targets:
                    continue
                targets = list(targets)
            payload = sample.payload.to_bytes()
            for live in targets:
                try:
                    with live.lock:
                        self._process(live, payload)
                except Exception:  # a bug must not silence the session's other frames, nor other sessions
                    log.exception("session %s: frame processing failed", live.session_id)

    def _process(self, live: _Live, payload: bytes) -> None:
        if live.finished:
            return
        source = keys.sensor_key(live.sensor_id)
        try:
            frame = msg.decode_sensor_frame(payload, source=source)
        except RecordingError as exc:
            self._reject(live, None, exc.reason)
            return
        result = live.session.push(frame)
        if result.skipped and result.error:
            self._reject(live, frame.t, result.error)
        now = time.monotonic()
        if live.clock is None:  # the session's clock (result.t): continuous across a reset of the sensor's
            live.clock = (result.t, now)
        elif (now - live.clock[1]) - (result.t - live.clock[0]) > BEHIND_WARNING_S:
            if not live.behind:  # once per build-up: the service cannot keep up
                log.warning("session %s runs %.0f s behind its sensor", live.session_id, BEHIND_WARNING_S)
            live.behind = True
        else:
            live.behind = False
        if now - live.last_frame_sent >= self.frame_interval:
            live.last_frame_sent = now
            self._send(live.publishers["frame"].put, msg.encode_frame(result))
        for event in result.events:
            if event.type == "rep_completed":
                rep = msg.rep_message(event, live.session_id, live.session.exercise)
                self._send(live.publishers["rep"].put, msg.encode(rep))
            else:
                event_message = msg.EventMessage(session_id=live.session_id, event=event)
                self._send(live.publishers["event"].put, msg.encode(event_message))
        self._publish_status(live)
        if live.session.done:
            self._finalise(live, reason="set_completed")

    def _reject(self, live: _Live, t: float | None, reason: str) -> None:
        event = msg.FrameRejected(t=t, sensor_id=live.sensor_id, reason=reason)
        self._send(live.publishers["event"].put, msg.encode(msg.EventMessage(session_id=live.session_id, event=event)))
        now = time.monotonic()
        if now - self._rejected_logged.get(live.sensor_id, -float("inf")) >= 1.0:  # at most one line a second
            self._rejected_logged[live.sensor_id] = now
            log.warning("sensor %s: frame rejected: %s", live.sensor_id, reason)

    # ---------------------------------------------------------------------------- results out

    @staticmethod
    def _send(send: Callable[[Any], None], payload: Any) -> None:
        """Publish on the calling thread (a put costs ~20 µs of it; with the GIL let go in its system calls)."""
        try:
            send(payload)
        except Exception:  # a closed link or an undeclared publisher must not stop the others' results
            log.exception("publishing a result failed")

    def _publish_status(self, live: _Live, force: bool = False) -> None:
        signature = live.session.progress
        now = time.monotonic()
        if force or signature != live.last_status or now - live.last_status_sent >= STATUS_HEARTBEAT_S:
            live.last_status, live.last_status_sent = signature, now
            status = live.session.status()
            self._send(
                live.publishers["status"].put, msg.encode(msg.wrap(msg.StatusMessage, status, sensor_id=live.sensor_id))
            )

    def _summary_message(self, live: _Live) -> msg.SummaryMessage:
        state = "finished" if live.finished else live.session.status().state
        return msg.wrap(msg.SummaryMessage, live.session.summary(), sensor_id=live.sensor_id, state=state)

    def _finalise(self, live: _Live, reason: str) -> msg.SummaryMessage:
        """Finish `live` (caller holds live.lock): final status and summary out, log, forget. Idempotent."""
        if live.finished:
            with self._lock:
                return self._finished[live.session_id]
        live.session.finish()
        live.finished = True
        summary = self._summary_message(live)
        self._publish_status(live, force=True)
        payload = msg.encode(summary)
        summary_key = keys.session_key(keys.SESSION_SUMMARY, live.session_id)
        self._send(lambda p: self.zsession.put(summary_key, p, encoding=JSON, congestion_control=BLOCK), payload)
        self._append_log(payload)
        with self._lock:
            self._running.pop(live.session_id, None)
            siblings = self._by_sensor.get(live.sensor_id, [])
            if live in siblings:
                siblings.remove(live)
            if not siblings:
                self._by_sensor.pop(live.sensor_id, None)
                self._thread_of_sensor.pop(live.sensor_id, None)
            self._finished[live.session_id] = summary
            while len(self._finished) > FINISHED_KEPT:
                self._finished.popitem(last=False)
        # After everything the session published (puts are synchronous): a stop reply never overtakes it.
        self._undeclare(live)
        log.info("session %s finished (%s): %d reps counted", live.session_id, reason, summary.counted)
        return summary

    def _append_log(self, payload: bytes) -> None:
        if self.log_path is None:
            return
        try:
            with self._log_lock:
                self.log_path.parent.mkdir(parents=True, exist_ok=True)
                # One write(2) with O_APPEND: lines of services sharing the file never interleave.
                fd = os.open(self.log_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
                try:
                    os.write(fd, payload + b"\n")
                finally:
                    os.close(fd)
        except OSError as exc:  # the summary was published; losing the log line must not lose the session
            log.error("cannot append to session log %s: %s", self.log_path, exc)

    # ---------------------------------------------------------------------------------- queries

    def _defer(self, handler: Callable[[zenoh.Query], None]) -> Callable[[zenoh.Query], None]:
        """A queryable callback that runs `handler` on the control thread (creating a Session takes a while)."""

        def callback(query: zenoh.Query) -> None:
            try:
                self._control.submit(self._answer, handler, query)
            except RuntimeError:
                self._reply_error(query, msg.ControlError("internal", "the service is shutting down"))

        return callback

    def _answer(self, handler: Callable[[zenoh.Query], None], query: zenoh.Query) -> None:
        try:
            handler(query)
        except msg.ControlError as exc:
            self._reply_error(query, exc)
        except Exception as exc:
            log.exception("query %s failed", query.key_expr)
            # The exception's text stays in the log: it may hold server paths, which a remote client must not see.
            self._reply_error(query, msg.ControlError("internal", f"{type(exc).__name__} in the service; see its log"))
        finally:
            query.drop()

    @staticmethod
    def _reply_error(query: zenoh.Query, error: msg.ControlError) -> None:
        query.reply_err(msg.encode(error.message), encoding=JSON)

    @staticmethod
    def _payload(query: zenoh.Query) -> bytes | None:
        return query.payload.to_bytes() if query.payload is not None else None

    def _on_start_query(self, query: zenoh.Query) -> None:
        request = msg.parse_request(msg.StartRequest, self._payload(query), keys.CONTROL_START)
        reply = self.start_session(request)
        query.reply(keys.CONTROL_START, msg.encode(reply), encoding=JSON)

    def _on_stop_query(self, query: zenoh.Query) -> None:
        request = msg.parse_request(msg.StopRequest, self._payload(query), keys.CONTROL_STOP)
        summary = self.stop_session(request.session_id)
        query.reply(keys.CONTROL_STOP, msg.encode(summary), encoding=JSON)

    def _on_profiles_query(self, query: zenoh.Query) -> None:
        with query:
            query.reply(keys.PROFILES, self._profiles_payload(), encoding=JSON)

    _profiles_cache: bytes | None = None

    def _profiles_payload(self) -> bytes:
        if self._profiles_cache is None:
            self._profiles_cache = msg.encode(msg.profiles_message())
        return self._profiles_cache

    def _on_summary_query(self, query: zenoh.Query) -> None:
        with query:
            asked = query.key_expr
            with self._lock:
                running = list(self._running.values())
                finished = list(self._finished.items())
            answered_ids = set()
            for live in running:
                key = keys.session_key(keys.SESSION_SUMMARY, live.session_id)
                if asked.intersects(zenoh.KeyExpr(key)):
                    with live.lock:
                        summary = self._finished[live.session_id] if live.finished else self._summary_message(live)
                    query.reply(key, msg.encode(summary), encoding=JSON)
                    answered_ids.add(live.session_id)
            for session_id, summary in finished:
                if session_id in answered_ids:
                    continue
                key = keys.session_key(keys.SESSION_SUMMARY, session_id)
                if asked.intersects(zenoh.KeyExpr(key)):
                    query.reply(key, msg.encode(summary), encoding=JSON)
                    answered_ids.add(session_id)
            # An unknown session gets no reply rather than an error: another service may know it.


def default_log_path() -> Path:
    """Where `kinescore serve` appends finished sessions: $XDG_DATA_HOME/kinescore/sessions.jsonl."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "kinescore" / "sessions.jsonl"
