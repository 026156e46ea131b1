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
their set is complete, a stop request, an idle timeout or the service's shutdown, and each finished
session is published, kept for late summary queries and appended to a JSONL log (session_log.py:
checkpoints of running sessions, the index rebuilt at start-up, ids never given twice).

Isolation (docs/security.md): a session has an owner, read from the control key
(`kinescore/control/{owner}/start`, which a secure deployment's ACL lets only the certificate of that
name use); an owner's sessions are named `{owner}.<hex>` and only it may stop them. Limits.py says how
many sessions a service and a client may run and how fast a sensor may send. Results are put with
congestion control DROP: a subscriber that does not read fills only its own link's queue, whose
messages Zenoh then drops, and the frame thread waits at most `wait_before_drop` once.

One module, one class: control, frames, queries and the log all read and write the same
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
from kinescore.transport.deployment import Deployment, check_name
from kinescore.transport.limits import Limits, SensorRateLimit, return_freed_memory
from kinescore.transport.session_log import SessionLog, log_record, now_iso

log = logging.getLogger("kinescore.serve")
JSON = zenoh.Encoding.APPLICATION_JSON
DROP = zenoh.CongestionControl.DROP
STATUS_HEARTBEAT_S = 1.0
FRAME_QUEUE = 8192  # sensor frames Zenoh holds for each frame thread; when full, Zenoh pushes back (no loss)
FINISHED_KEPT = 1000  # finished sessions whose summary stays queryable (kept as JSON bytes, ~3 kB each)
HOUSEKEEPING_S = 0.5  # how often idle sessions are looked for
SLOW_PUT_S = 0.0005  # a put that took this long waited for a full link queue (its subscriber is slow)
BEHIND_WARNING_S = 3.0  # a session this far behind its sensor's clock gets a warning in the log
# A frame thread polls its channel this long after a frame before it blocks (at most this much CPU per
# frame; at 50 sessions × 30 Hz a frame comes every 0.7 ms, so a loaded service never sleeps).
POLL_S = 0.002


@dataclass(eq=False)
class _Live:
    """One running session and everything the service keeps for it."""

    session: Session
    sensor_id: str
    owner: str | None  # None: started through the owner-less control keys (an open service, or an admin)
    publishers: dict[str, zenoh.Publisher]
    token: zenoh.LivelinessToken
    lock: threading.Lock = field(default_factory=threading.Lock)  # guards `session`
    finished: bool = False
    last_frame_at: float = field(default_factory=time.monotonic)  # for the idle timeout
    rejected: int = 0  # frames the service could not read (never pushed to the Session)
    dropped: int = 0  # frames beyond the sensor's rate limit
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
    log_path: JSONL file each finished session's summary is appended to (None: no log); its
    checkpoints go beside it, and both are read back at start (session_log.py).
    limits: sessions per service and client, idle timeout, frames a second per sensor.
    deployment: a secure deployment's clients: an owner must be a game, on its own sensors.
    """

    def __init__(
        self,
        zsession: zenoh.Session,
        *,
        frame_rate_hz: float | None = None,
        log_path: str | Path | None = None,
        frame_threads: int = FRAME_THREADS,
        limits: Limits | None = None,
        deployment: Deployment | None = None,
    ) -> None:
        if frame_rate_hz is not None and not frame_rate_hz > 0:
            raise ValueError(f"frame rate must be positive (Hz), got {frame_rate_hz}")
        if frame_threads < 1:
            raise ValueError(f"frame_threads must be at least 1, got {frame_threads}")
        warm_up_filter()  # before any frame: the first frames of the first sessions must not wait for a compiler
        self.zsession = zsession
        self.frame_interval = 0.0 if frame_rate_hz is None else 1.0 / frame_rate_hz
        self.log_path = Path(log_path) if log_path is not None else None
        self.limits = limits if limits is not None else Limits(max_frame_rate_hz=None)
        self.deployment = deployment
        self._rate_limit = (
            SensorRateLimit(self.limits.max_frame_rate_hz) if self.limits.max_frame_rate_hz is not None else None
        )
        self._lock = threading.RLock()  # guards the dicts below
        self._running: dict[str, _Live] = {}
        self._by_sensor: dict[str, list[_Live]] = {}
        self._thread_of_sensor: dict[str, int] = {}  # which frame thread runs a sensor's sessions
        self._session_log = SessionLog(self.log_path, keep_finished=FINISHED_KEPT)
        recovered = self._session_log.recover()
        # Finished sessions: id -> (owner, summary JSON); every id this service or its log ever gave out.
        self._finished: OrderedDict[str, tuple[str | None, bytes]] = recovered.finished
        self._used_ids: set[str] = recovered.used_ids
        if recovered.finished or recovered.interrupted:
            log.info(
                "session log %s: %d finished sessions known, %d cut off by a crash recorded as interrupted",
                self.log_path, len(recovered.used_ids), len(recovered.interrupted),
            )  # fmt: skip
        if recovered.bad_lines:
            log.warning("session log %s: %d lines that are not sessions left out", self.log_path, recovered.bad_lines)
        self._control = ThreadPoolExecutor(max_workers=1, thread_name_prefix="kinescore-control")
        self._closed = False
        self._drain_deadline = float("inf")
        self._rejected_logged: dict[str, float] = {}
        self._dropped_logged: dict[str, float] = {}
        self.slow_puts = 0  # puts that waited for a full link queue (counted; Zenoh drops beyond its wait)
        self._ended_since_trim = 0
        self._housekeeping_stop = threading.Event()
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
        ]
        for key in (keys.CONTROL_START, keys.ALL_OWNED_STARTS):
            self._queryables.append(zsession.declare_queryable(key, self._defer(self._on_start_query)))
        for key in (keys.CONTROL_STOP, keys.ALL_OWNED_STOPS):
            self._queryables.append(zsession.declare_queryable(key, self._defer(self._on_stop_query)))
        self._housekeeper = threading.Thread(target=self._housekeeping, name="kinescore-housekeeping", daemon=True)
        self._housekeeper.start()

    # ------------------------------------------------------------------------------------- control

    def start_session(self, request: msg.StartRequest, owner: str | None = None) -> msg.StartReply:
        """Create and register a session for `owner`; ControlError saying why when it cannot be honoured."""
        sensor_id = self._check_ids(request, owner)
        self._check_allowed(owner, sensor_id)
        exercise = msg.check_exercise(request.exercise)
        session_id = request.session_id or (f"{owner}." if owner else "") + uuid.uuid4().hex
        self._check_free(session_id, owner)
        try:
            session = Session(exercise, height_m=request.height_m, session_id=session_id, overrides=request.overrides)
        except ValueError as exc:
            raise msg.ControlError(
                "bad_profile", f"exercise {exercise!r} with set={request.overrides}: {exc}"
            ) from None
        # DROP: a subscriber that does not read (a blocked callback, a stalled link) fills its own link's
        # queue; Zenoh waits `wait_before_drop` (config.SEND_QUEUE: 20 ms) for room once, marks the queue
        # congested and drops at once after that, until the link drains. Other links, other sessions go on.
        # Not express: an express message takes a whole batch of the queue; batched, 16 batches hold hundreds.
        publishers = {
            name: self.zsession.declare_publisher(
                keys.session_key(template, session_id),
                encoding=JSON,
                congestion_control=DROP,
            )
            for name, template in (
                ("frame", keys.SESSION_FRAME),
                ("rep", keys.SESSION_REP),
                ("event", keys.SESSION_EVENT),
                ("status", keys.SESSION_STATUS),
            )
        }
        token = self.zsession.liveliness().declare_token(keys.session_key(keys.SESSION_LIVELINESS, session_id))
        live = _Live(session=session, sensor_id=sensor_id, owner=owner, publishers=publishers, token=token)
        try:
            with self._lock:
                self._check_free(session_id, owner)  # again: shutdown, the same id or other starts came meanwhile
                self._running[session_id] = live
                self._used_ids.add(session_id)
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
            self._checkpoint(live)  # a session cut off before its first repetition still leaves a record
        log.info("session %s started: %s on sensor %s for %s", session_id, exercise, live.sensor_id, owner or "-")
        return msg.StartReply(session_id=session_id, sensor_id=live.sensor_id, exercise=exercise)

    def _check_free(self, session_id: str, owner: str | None) -> None:
        with self._lock:
            if self._closed:
                raise msg.ControlError("internal", "the service is shutting down")
            if session_id in self._used_ids:
                raise msg.ControlError(
                    "session_exists",
                    f"session_id {session_id!r} has been used on this service (ids are never given twice); "
                    "leave it out to get a fresh one",
                )
            if len(self._running) >= self.limits.max_sessions:
                raise msg.ControlError(
                    "limit_reached",
                    f"the service runs {len(self._running)} sessions, its limit (--max-sessions); "
                    "stop one or try again later",
                )
            mine = sum(1 for live in self._running.values() if live.owner == owner)
            if mine >= self.limits.max_sessions_per_client:
                raise msg.ControlError(
                    "limit_reached",
                    f"{'client ' + repr(owner) if owner else 'this client'} runs {mine} sessions, the limit per "
                    "client (--max-sessions-per-client); stop one first",
                )

    def _check_allowed(self, owner: str | None, sensor_id: str) -> None:
        """In a secure deployment, an owner is a game and uses its own sensors (no owner: an admin)."""
        if self.deployment is None or owner is None:
            return
        client = self.deployment.by_name.get(owner)
        if client is None or client.role != "game":
            raise msg.ControlError("forbidden", f"{owner!r} is not a game of this deployment: it cannot start sessions")
        if sensor_id not in client.sensors:
            raise msg.ControlError(
                "forbidden", f"sensor {sensor_id!r} is not one of {owner!r}'s ({', '.join(client.sensors) or 'none'})"
            )

    @staticmethod
    def _undeclare(live: _Live) -> None:
        live.token.undeclare()
        for publisher in live.publishers.values():
            publisher.undeclare()

    @staticmethod
    def _check_ids(request: msg.StartRequest, owner: str | None) -> str:
        try:
            if request.session_id is not None:
                keys.check_id(request.session_id, "session_id")
            sensor_id = keys.check_id(request.sensor_id, "sensor_id")
        except ValueError as exc:
            raise msg.ControlError("bad_request", str(exc)) from None
        if owner and request.session_id is not None and not request.session_id.startswith(f"{owner}."):
            raise msg.ControlError(
                "bad_request", f"session_id {request.session_id!r} must start with {owner + '.'!r}, its owner's name"
            )
        return sensor_id

    def stop_session(self, session_id: str, owner: str | None = None) -> msg.SummaryMessage:
        """Finish a running session (or return a finished one's summary); ControlError if unknown.

        owner: who asks (None: no owner, i.e. anyone on an open service, an admin on a secure one); another
        owner's session is unknown to it, so that a client cannot tell which ids exist.
        """
        with self._lock:
            live = self._running.get(session_id)
            finished = self._finished.get(session_id)
        unknown = msg.ControlError("unknown_session", f"no session {session_id!r} of yours on this service")
        if live is not None:
            if owner is not None and live.owner != owner:
                raise unknown
            with live.lock:
                return self._finalise(live, reason="stopped")
        if finished is not None:
            if owner is not None and finished[0] != owner:
                raise unknown
            return msg.SummaryMessage.model_validate_json(finished[1])
        raise unknown

    def sessions(self) -> list[str]:
        with self._lock:
            return list(self._running)

    def close(self, drain_s: float = 0.5) -> list[msg.SummaryMessage]:
        """Stop taking frames, let queued ones through (up to drain_s), finish every session. Idempotent.

        The sessions' publishers and tokens are left to the Zenoh session's close (undeclaring them one by
        one took ~2 ms a session: 500 sessions made SIGTERM take 5.6 s).
        """
        with self._lock:
            if self._closed:
                return []
            self._closed = True
            running = list(self._running.values())
        self._housekeeping_stop.set()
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
                summaries.append(self._finalise(live, reason="shutdown", undeclare=False))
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
            if self._rate_limit is not None and not self._rate_limit.allow(sensor_id, time.monotonic()):
                self._drop(sensor_id)  # before the lock: a flood costs a bucket check a frame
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

    def _drop(self, sensor_id: str) -> None:
        """A frame beyond the sensor's rate: counted in each of its sessions' errors, logged once a second."""
        targets = list(self._by_sensor.get(sensor_id, ()))  # a copy under the GIL: others change it under the lock
        if not targets:
            return
        for live in targets:
            live.dropped += 1
        now = time.monotonic()
        if now - self._dropped_logged.get(sensor_id, -float("inf")) >= 1.0:
            self._dropped_logged[sensor_id] = now
            log.warning(
                "sensor %s sends faster than %.0f frames/s: frames dropped (%d so far in session %s)",
                sensor_id, self.limits.max_frame_rate_hz, targets[0].dropped, targets[0].session_id,
            )  # fmt: skip

    def _process(self, live: _Live, payload: bytes) -> None:
        if live.finished:
            return
        live.last_frame_at = time.monotonic()
        source = keys.sensor_key(live.sensor_id)
        try:
            frame = msg.decode_sensor_frame(payload, source=source)
        except RecordingError as exc:
            live.rejected += 1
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
                self._checkpoint(live)  # a crash from now on loses at most the repetition in progress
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

    def _send(self, send: Callable[[Any], None], payload: Any) -> None:
        """Publish on the calling thread (a put costs ~20 µs of it; with the GIL let go in its system calls)."""
        started = time.perf_counter()
        try:
            send(payload)
        except Exception:  # a closed link or an undeclared publisher must not stop the others' results
            log.exception("publishing a result failed")
        if time.perf_counter() - started > SLOW_PUT_S:
            self.slow_puts += 1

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
        """The summary so far; its `errors` include the frames the service refused or dropped before the Session."""
        state = "finished" if live.finished else live.session.status().state
        summary = live.session.summary()
        errors = summary.errors + live.rejected + live.dropped
        return msg.wrap(msg.SummaryMessage, summary, sensor_id=live.sensor_id, state=state, errors=errors)

    def _service_fields(self, live: _Live) -> dict[str, Any]:
        return {"owner": live.owner, "frames_rejected": live.rejected, "frames_dropped": live.dropped}

    def _checkpoint(self, live: _Live) -> None:
        """The summary so far into the checkpoints (caller holds live.lock)."""
        if self.log_path is None:
            return
        payload = msg.encode(self._summary_message(live))
        self._session_log.checkpoint(live.session_id, log_record(payload, **self._service_fields(live)))

    def _finalise(self, live: _Live, reason: str, undeclare: bool = True) -> msg.SummaryMessage:
        """Finish `live` (caller holds live.lock): final status and summary out, log, forget. Idempotent."""
        if live.finished:
            with self._lock:
                return msg.SummaryMessage.model_validate_json(self._finished[live.session_id][1])
        live.session.finish()
        live.finished = True
        summary = self._summary_message(live)
        self._publish_status(live, force=True)
        payload = msg.encode(summary)
        summary_key = keys.session_key(keys.SESSION_SUMMARY, live.session_id)
        self._send(lambda p: self.zsession.put(summary_key, p, encoding=JSON, congestion_control=DROP), payload)
        fields = self._service_fields(live)
        self._session_log.finished(live.session_id, log_record(payload, **fields, ended=reason, finished_at=now_iso()))
        with self._lock:
            self._running.pop(live.session_id, None)
            siblings = self._by_sensor.get(live.sensor_id, [])
            if live in siblings:
                siblings.remove(live)
            if not siblings:
                self._by_sensor.pop(live.sensor_id, None)
                self._thread_of_sensor.pop(live.sensor_id, None)
                if self._rate_limit is not None:
                    self._rate_limit.forget(live.sensor_id)
            self._finished[live.session_id] = (live.owner, payload)
            while len(self._finished) > FINISHED_KEPT:
                self._finished.popitem(last=False)
            self._ended_since_trim += 1
        # After everything the session published (puts are synchronous): a stop reply never overtakes it.
        if undeclare:
            self._undeclare(live)
        log.info("session %s finished (%s): %d reps counted", live.session_id, reason, summary.counted)
        return summary

    # ------------------------------------------------------------------------------ housekeeping

    def _housekeeping(self) -> None:
        """Every HOUSEKEEPING_S: finish sessions idle beyond the limit; give freed memory back."""
        while not self._housekeeping_stop.wait(HOUSEKEEPING_S):
            try:
                self._expire_idle(time.monotonic())
                with self._lock:
                    trim, self._ended_since_trim = self._ended_since_trim > 0 and not self._running, 0
                if trim:  # only when no session runs: a trim walks the heap (~ms), never beside live frames
                    return_freed_memory()
            except Exception:  # housekeeping must outlive a bug in one round
                log.exception("housekeeping failed")

    def _expire_idle(self, now: float) -> None:
        timeout = self.limits.idle_timeout_s
        if timeout is None:
            return
        with self._lock:
            idle = [live for live in self._running.values() if now - live.last_frame_at > timeout]
        for live in idle:
            with live.lock:
                if not live.finished:
                    log.warning("session %s had no frame for %.0f s: finished", live.session_id, timeout)
                    self._finalise(live, reason="idle")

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

    @staticmethod
    def _control_key(query: zenoh.Query) -> tuple[str, str | None]:
        """The query's key and the owner it names; a wildcard is refused (it is not a request to one key)."""
        key = str(query.key_expr)
        if "*" in key or "$" in key:
            raise msg.ControlError(
                "bad_request", f"{key}: a control query names its key exactly ({keys.CONTROL_START}, ...), no wildcard"
            )
        parts = key.split("/")
        if len(parts) == 3:
            return key, None
        try:
            return key, check_name(parts[2], "owner")
        except ValueError as exc:
            raise msg.ControlError("bad_request", f"{key}: {exc}") from None

    def _on_start_query(self, query: zenoh.Query) -> None:
        key, owner = self._control_key(query)
        request = msg.parse_request(msg.StartRequest, self._payload(query), key)
        reply = self.start_session(request, owner)
        query.reply(key, msg.encode(reply), encoding=JSON)

    def _on_stop_query(self, query: zenoh.Query) -> None:
        key, owner = self._control_key(query)
        request = msg.parse_request(msg.StopRequest, self._payload(query), key)
        summary = self.stop_session(request.session_id, owner)
        query.reply(key, msg.encode(summary), encoding=JSON)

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
                        if live.finished:
                            payload = self._finished[live.session_id][1]
                        else:
                            payload = msg.encode(self._summary_message(live))
                    query.reply(key, payload, encoding=JSON)
                    answered_ids.add(live.session_id)
            for session_id, (_, payload) in finished:
                if session_id in answered_ids:
                    continue
                key = keys.session_key(keys.SESSION_SUMMARY, session_id)
                if asked.intersects(zenoh.KeyExpr(key)):
                    query.reply(key, payload, encoding=JSON)
                    answered_ids.add(session_id)
            # An unknown session gets no reply rather than an error: another service may know it.


def default_log_path() -> Path:
    """Where `kinescore serve` appends finished sessions: $XDG_DATA_HOME/kinescore/sessions.jsonl."""
    base = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(base) / "kinescore" / "sessions.jsonl"
