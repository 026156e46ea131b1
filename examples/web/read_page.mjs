// Reads the live page in headless Chromium (playwright-core driving the system's Chromium): opens
// URL, prints `ready` once the page's Zenoh subscribers are declared, then watches the page until
// the set is finished (or --timeout seconds) and prints what it showed as one JSON line: the
// repetition rows, the status, the summary line, the cues, and the largest progress-bar fraction seen.
//
// usage: node read_page.mjs URL [--timeout SECONDS] [--chromium PATH] [--screenshot PNG]
// Exit status: 0 when the page showed a finished set, 1 otherwise (the JSON says what it showed).
import { chromium } from "playwright-core";

const args = process.argv.slice(2);
const option = (name, fallback) => {
  const at = args.indexOf(name);
  return at >= 0 && at + 1 < args.length ? args[at + 1] : fallback;
};
const url = args[0];
if (!url || url.startsWith("--")) {
  console.error("usage: node read_page.mjs URL [--timeout SECONDS] [--chromium PATH] [--screenshot PNG]");
  process.exit(2);
}
const timeoutMs = 1000 * Number(option("--timeout", "60"));
const executablePath = option("--chromium", process.env.CHROMIUM ?? "/usr/bin/chromium");
const screenshot = option("--screenshot", null);

const browser = await chromium.launch({
  executablePath,
  headless: true,
  // No network beyond loopback here: keep Chromium from reaching for Google's services.
  args: [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
  ],
});
const problems = [];
let finished = false;
let shown = {};
try {
  const page = await browser.newPage();
  page.on("pageerror", (error) => problems.push(`page error: ${error.message}`));
  page.on("console", (message) => {
    if (message.type() === "error") problems.push(`console: ${message.text()}`);
  });
  await page.goto(url);
  const connection = await page.waitForFunction(
    () => {
      const state = document.body.dataset.connection;
      return state === "ready" || state === "error" ? state : false;
    },
    null,
    { timeout: timeoutMs },
  );
  if ((await connection.jsonValue()) !== "ready") {
    throw new Error(`the page did not connect: ${await page.textContent("#connection")}`);
  }
  console.log("ready");
  const deadline = Date.now() + timeoutMs;
  let fractionMax = 0;
  const fractions = new Set();
  while (Date.now() < deadline) {
    const fraction = await page.getAttribute("#progress-label", "data-fraction");
    if (fraction !== null) {
      fractions.add(fraction);
      fractionMax = Math.max(fractionMax, Number(fraction));
    }
    finished = (await page.getAttribute("#summary", "data-state")) === "finished";
    if (finished) break;
    await page.waitForTimeout(40);
  }
  shown = await page.evaluate(() => ({
    session: document.body.dataset.session ?? null,
    reps: [...document.querySelectorAll("#reps tr")].map((row) => ({
      index: Number(row.dataset.index),
      side: row.dataset.side,
      score: row.dataset.score === "" ? null : Number(row.dataset.score),
      partial: row.dataset.partial === "true",
      source: row.dataset.source,
      text: [...row.cells].map((cell) => cell.textContent).join(" | "),
    })),
    status: { ...document.getElementById("status").dataset, text: document.getElementById("status").textContent },
    summary: { ...document.getElementById("summary").dataset, text: document.getElementById("summary").textContent },
    cues: [...document.querySelectorAll("#cues li")].map((item) => ({ code: item.dataset.code, text: item.textContent })),
    events: [...document.querySelectorAll("#events li")].map((item) => item.dataset.type),
  }));
  Object.assign(shown, { fraction_max: fractionMax, fractions_seen: fractions.size });
  if (screenshot !== null) await page.screenshot({ path: screenshot, fullPage: true });
} catch (error) {
  problems.push(String(error));
} finally {
  await browser.close();
}
console.log(JSON.stringify({ finished, problems, ...shown }));
process.exit(finished ? 0 : 1);
