// Load one page in Debian's Chromium, headless, through playwright-core, and print what a user
// would notice as one JSON object on stdout: console errors, uncaught page errors, responses
// with a status of 400 or more, requests that failed, and each <img>'s natural size (0 when it
// did not load). A full-page screenshot goes to the second argument.
//
// Usage: node check_page.mjs URL SCREENSHOT.png [TIMEOUT_MS]
import { chromium } from "playwright-core";

const [url, shot, timeoutArg] = process.argv.slice(2);
if (!url || !shot) {
  console.error("usage: node check_page.mjs URL SCREENSHOT.png [TIMEOUT_MS]");
  process.exit(2);
}
const timeout = Number(timeoutArg ?? 120000);
const executablePath = process.env.CHROMIUM ?? "/usr/bin/chromium";

// The flags keep Chromium off the network (this machine's closed network refuses its
// background connections) and out of any user profile.
const browser = await chromium.launch({
  executablePath,
  headless: true,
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
const report = { console_errors: [], page_errors: [], bad_responses: [], failed_requests: [], images: [] };
try {
  const page = await browser.newPage({ viewport: { width: 1300, height: 900 } });
  page.on("console", (m) => {
    if (m.type() === "error") report.console_errors.push(m.text());
  });
  page.on("pageerror", (e) => report.page_errors.push(String(e)));
  page.on("response", (r) => {
    if (r.status() >= 400) report.bad_responses.push(`${r.status()} ${r.url()}`);
  });
  page.on("requestfailed", (r) => report.failed_requests.push(`${r.url()} ${r.failure()?.errorText ?? ""}`));
  const response = await page.goto(url, { waitUntil: "networkidle", timeout });
  report.status = response ? response.status() : null;
  report.title = await page.title();
  report.images = await page.$$eval("img", (imgs) =>
    imgs.map((i) => ({ src: i.getAttribute("src"), width: i.naturalWidth, height: i.naturalHeight, complete: i.complete })),
  );
  await page.screenshot({ path: shot, fullPage: true });
} finally {
  await browser.close();
}
console.log(JSON.stringify(report));
