// kinescore in a browser: opens a Zenoh session through the remote-api plugin's websocket
// (@eclipse-zenoh/zenoh-ts), subscribes to every session's frames, repetitions, events and status,
// and draws the newest session (view.ts). Page parameters:
//   ?router=ws://HOST:PORT   the plugin's websocket (default: this page's host, port 10000)
//   ?session=ID              follow one session id instead of every session (`*`)

import { Config, Reply, Sample, Session } from "@eclipse-zenoh/zenoh-ts";

import {
  KEYS,
  parseObject,
  sessionOf,
  type EventMessage,
  type FrameMessage,
  type RepMessage,
  type StatusMessage,
  type SummaryMessage,
} from "./messages.js";
import { SessionView } from "./view.js";

const params = new URLSearchParams(window.location.search);
const router = params.get("router") ?? `ws://${window.location.hostname || "127.0.0.1"}:10000`;
const followed = params.get("session") ?? "*";
const view = new SessionView();

/** A subscriber callback: the sample's JSON object to `show` if it belongs to the session on screen. */
function handle<T>(show: (message: T, sessionId: string) => void): (sample: Sample) => void {
  return (sample: Sample) => {
    const key = sample.keyexpr().toString();
    try {
      const message = parseObject<T>(key, sample.payload().toString());
      const sessionId = sessionOf(key);
      if (view.follows(sessionId)) show(message, sessionId);
    } catch (error) {
      view.error(String(error));
    }
  };
}

/** The session's summary (running or finished), asked once: it holds the targets the bar is drawn to. */
async function askTargets(zenoh: Session, sessionId: string): Promise<void> {
  await zenoh.get(KEYS.summary(sessionId), {
    handler: (reply: Reply) => {
      const result = reply.result();
      if (!(result instanceof Sample)) return;
      const summary = parseObject<SummaryMessage>(KEYS.summary(sessionId), result.payload().toString());
      if (summary.session_id === sessionId) view.showSummary(summary);
    },
  });
}

async function main(): Promise<void> {
  view.connected(`connecting to ${router} …`, "connecting");
  const zenoh = await Session.open(new Config(router));
  const asked = new Set<string>();
  const needTargets = (sessionId: string): void => {
    if (view.hasTargets() || asked.has(sessionId)) return;
    asked.add(sessionId);
    askTargets(zenoh, sessionId).catch((error) => view.error(`summary of ${sessionId}: ${String(error)}`));
  };
  await zenoh.declareSubscriber(KEYS.status(followed), {
    handler: handle<StatusMessage>((status, sessionId) => {
      view.showStatus(status);
      needTargets(sessionId);
    }),
  });
  await zenoh.declareSubscriber(KEYS.frame(followed), {
    handler: handle<FrameMessage>((frame, sessionId) => {
      needTargets(sessionId);
      view.showFrame(frame);
    }),
  });
  await zenoh.declareSubscriber(KEYS.rep(followed), {
    handler: handle<RepMessage>((rep) => view.showRep(rep)),
  });
  await zenoh.declareSubscriber(KEYS.event(followed), {
    handler: handle<EventMessage>((event) => view.showEvent(event)),
  });
  await zenoh.declareSubscriber(KEYS.summary(followed), {
    handler: handle<SummaryMessage>((summary) => view.showSummary(summary)),
  });
  view.connected(`connected to ${router}, following session ${followed}`, "ready");
}

main().catch((error) => view.connected(`cannot reach ${router}: ${String(error)}`, "error"));
