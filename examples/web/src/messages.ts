// The parts of kinescore's messages (docs/protocol.md) this page reads, and the key expressions it
// uses. Only the fields the page shows are typed; every other field is ignored, as the protocol asks
// of clients (fields may be added without a new schema version).

export const KEYS = {
  frame: (session: string) => `kinescore/session/${session}/frame`,
  rep: (session: string) => `kinescore/session/${session}/rep`,
  event: (session: string) => `kinescore/session/${session}/event`,
  status: (session: string) => `kinescore/session/${session}/status`,
  summary: (session: string) => `kinescore/session/${session}/summary`,
};

/** The session id of a concrete session key: `kinescore/session/{session_id}/...`. */
export function sessionOf(key: string): string {
  return key.split("/")[2] ?? "";
}

/** Per-frame progress toward the target, when the service sends it (issue 14's protocol for games). */
export interface Progress {
  phase?: string;
  fraction?: number;
  rep?: number;
}

export interface FrameMessage {
  session_id: string;
  t: number;
  angles_deg: Record<string, number | null>;
  skipped?: boolean;
  progress?: Progress | null;
}

export interface RepMessage {
  session_id: string;
  exercise: string;
  index: number;
  side: "left" | "right" | "both";
  rom: Record<string, number>;
  partial: boolean;
  score: number | null;
}

export interface SessionEvent {
  type: string;
  t: number | null;
  // A cue (issue 14): a stable code and a text for the person; other events carry other fields.
  code?: string;
  text?: string;
  [field: string]: unknown;
}

export interface EventMessage {
  session_id: string;
  event: SessionEvent;
}

export interface StatusMessage {
  session_id: string;
  exercise: string;
  state: "waiting" | "running" | "finished";
  reps_done: number;
  reps_target: number;
  score: number | null;
  t: number | null;
}

export interface SummaryMessage {
  session_id: string;
  exercise: string;
  state: string;
  counted: number;
  partial: number;
  reps_target: number;
  reps: Omit<RepMessage, "session_id" | "exercise">[];
  target_rom: Record<string, number>;
  score_mean: number | null;
}

/** A payload as a JSON object, or an Error saying which key sent something else. */
export function parseObject<T>(key: string, text: string): T {
  let value: unknown;
  try {
    value = JSON.parse(text);
  } catch (error) {
    throw new Error(`${key}: the payload is not JSON (${String(error)})`);
  }
  if (typeof value !== "object" || value === null || Array.isArray(value)) {
    throw new Error(`${key}: the payload is not a JSON object`);
  }
  return value as T;
}
