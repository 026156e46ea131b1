// What the page shows of one session, drawn into the elements of index.html: the status line, a bar
// of the movement toward the target range of motion, the cues, and a table row per repetition. Every
// value the page shows is also in a data-* attribute, so a test (or another script) reads the page
// without parsing its text.

import type { EventMessage, FrameMessage, RepMessage, StatusMessage, SummaryMessage } from "./messages.js";

/** The bar is drawn up to 125 % of the target, so that going beyond the target shows. */
const BAR_SPAN = 1.25;
/** Cues kept on screen, newest first. */
const CUES_SHOWN = 5;

function element<T extends HTMLElement>(id: string): T {
  const found = document.getElementById(id);
  if (found === null) throw new Error(`index.html has no element #${id}`);
  return found as T;
}

/** The fraction of the target reached in this frame, and what it was measured on. */
export interface FrameProgress {
  fraction: number;
  joint: string | null;
  angle: number | null;
  phase: string | null;
}

/**
 * The frame's own `progress` when the service sends one; otherwise the first joint with a target
 * (the profile's primary signal, as the terminal demo draws it) against its target.
 */
export function frameProgress(frame: FrameMessage, targetRom: Record<string, number>): FrameProgress | null {
  const sent = frame.progress;
  if (sent && typeof sent.fraction === "number") {
    return { fraction: sent.fraction, joint: null, angle: null, phase: sent.phase ?? null };
  }
  const joint = Object.keys(targetRom)[0];
  const angle = joint === undefined ? null : frame.angles_deg?.[joint];
  if (joint === undefined || angle === null || angle === undefined || !(targetRom[joint] > 0)) return null;
  return { fraction: Math.max(0, angle / targetRom[joint]), joint, angle, phase: null };
}

function romText(rom: Record<string, number>): string {
  return Object.entries(rom)
    .map(([joint, degrees]) => `${joint} ${degrees.toFixed(1)}°`)
    .join(", ");
}

export class SessionView {
  private sessionId: string | null = null;
  private targetRom: Record<string, number> = {};
  private readonly reps = new Map<number, RepMessage>();
  private readonly connection = element<HTMLElement>("connection");
  private readonly status = element<HTMLElement>("status");
  private readonly bar = element<HTMLElement>("progress-bar");
  private readonly barLabel = element<HTMLElement>("progress-label");
  private readonly cues = element<HTMLOListElement>("cues");
  private readonly events = element<HTMLOListElement>("events");
  private readonly rows = element<HTMLTableSectionElement>("reps");
  private readonly summary = element<HTMLElement>("summary");

  constructor() {
    element<HTMLElement>("target-mark").style.left = `${100 / BAR_SPAN}%`;
  }

  connected(text: string, state: "connecting" | "ready" | "error"): void {
    this.connection.textContent = text;
    this.connection.dataset.state = state;
    document.body.dataset.connection = state;
  }

  /** True when a message of `sessionId` is for the session on screen (a new session replaces it). */
  follows(sessionId: string): boolean {
    if (this.sessionId === sessionId) return true;
    if (this.sessionId !== null && this.status.dataset.state !== "finished") return false;
    this.sessionId = sessionId;
    this.targetRom = {};
    this.reps.clear();
    this.rows.replaceChildren();
    this.cues.replaceChildren();
    this.events.replaceChildren();
    this.summary.textContent = "";
    delete this.summary.dataset.counted;
    document.body.dataset.session = sessionId;
    return true;
  }

  hasTargets(): boolean {
    return Object.keys(this.targetRom).length > 0;
  }

  setTargets(targetRom: Record<string, number>): void {
    this.targetRom = targetRom;
  }

  showStatus(status: StatusMessage): void {
    const score = status.score === null ? "–" : status.score.toFixed(1);
    this.status.textContent =
      `${status.exercise}: ${status.state}, ${status.reps_done}/${status.reps_target} repetitions, mean score ${score}`;
    Object.assign(this.status.dataset, {
      state: status.state,
      repsDone: String(status.reps_done),
      repsTarget: String(status.reps_target),
    });
  }

  showFrame(frame: FrameMessage): void {
    if (frame.skipped) return;
    const progress = frameProgress(frame, this.targetRom);
    if (progress === null) return;
    const width = Math.min(progress.fraction, BAR_SPAN) / BAR_SPAN;
    this.bar.style.width = `${(100 * width).toFixed(1)}%`;
    this.bar.dataset.reached = String(progress.fraction >= 1);
    const what = progress.joint === null ? "" : `${progress.joint} ${progress.angle?.toFixed(1)}° · `;
    const phase = progress.phase === null ? "" : ` · ${progress.phase}`;
    this.barLabel.textContent = `${what}${Math.round(100 * progress.fraction)} % of the target${phase}`;
    this.barLabel.dataset.fraction = progress.fraction.toFixed(3);
  }

  /** A repetition's row; `source` says whether it came live (a rep message) or from the summary. */
  showRep(rep: RepMessage, source: "live" | "summary" = "live"): void {
    this.reps.set(rep.index, rep);
    const row = document.createElement("tr");
    Object.assign(row.dataset, {
      source,
      index: String(rep.index),
      side: rep.side,
      score: rep.score === null ? "" : String(rep.score),
      partial: String(rep.partial),
    });
    const cells = [
      String(rep.index),
      rep.side,
      rep.score === null ? "–" : rep.score.toFixed(1),
      romText(rep.rom),
      rep.partial ? "partial" : "counted",
    ];
    row.replaceChildren(
      ...cells.map((text) => {
        const cell = document.createElement("td");
        cell.textContent = text;
        return cell;
      }),
    );
    // Keep the rows in index order: messages on one key arrive in order, but a repetition the page
    // first learns from the summary may come after a later one.
    const after = [...this.rows.children].find((other) => Number((other as HTMLElement).dataset.index) > rep.index);
    const existing = this.rows.querySelector(`tr[data-index="${rep.index}"]`);
    if (existing !== null) existing.replaceWith(row);
    else this.rows.insertBefore(row, after ?? null);
  }

  showEvent(message: EventMessage): void {
    const event = message.event;
    const item = document.createElement("li");
    item.dataset.type = event.type;
    if (event.type === "cue") {
      item.dataset.code = String(event.code ?? "");
      item.textContent = String(event.text ?? event.code ?? "cue");
      this.cues.prepend(item);
      while (this.cues.children.length > CUES_SHOWN) this.cues.lastElementChild?.remove();
      return;
    }
    const at = typeof event.t === "number" ? `${event.t.toFixed(1)} s ` : "";
    item.textContent = `${at}${event.type}`;
    this.events.prepend(item);
    while (this.events.children.length > CUES_SHOWN) this.events.lastElementChild?.remove();
  }

  /** The final summary: any repetition missed live is filled in, and the set's outcome shown. */
  showSummary(summary: SummaryMessage): void {
    if (summary.target_rom) this.setTargets(summary.target_rom);
    if (summary.state !== "finished") return;
    for (const rep of summary.reps) {
      if (!this.reps.has(rep.index)) {
        this.showRep({ ...rep, session_id: summary.session_id, exercise: summary.exercise }, "summary");
      }
    }
    // The summary is the last word on the set, also when its final status went missing.
    this.showStatus({
      session_id: summary.session_id,
      exercise: summary.exercise,
      state: "finished",
      reps_done: summary.counted,
      reps_target: summary.reps_target,
      score: summary.score_mean,
      t: null,
    });
    const mean = summary.score_mean === null ? "–" : summary.score_mean.toFixed(1);
    this.summary.textContent =
      `Set finished: ${summary.counted}/${summary.reps_target} counted, ${summary.partial} partial, mean score ${mean}`;
    this.summary.dataset.counted = String(summary.counted);
    this.summary.dataset.state = summary.state;
  }

  error(text: string): void {
    const item = document.createElement("li");
    item.dataset.type = "page_error";
    item.textContent = text;
    this.events.prepend(item);
  }
}
