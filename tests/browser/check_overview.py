"""The overview page in a real browser: headless Chromium (Debian's ``chromium`` package) loads
OUTDIR/index.html from disk with no console error, its sorting and filtering work when driven
like a user (clicks on headers, typing in the box, the status menu), and a screenshot is taken
to look at. Also times a 1,000-row page (synthetic rows) opening, against an empty page.

    python tests/browser/check_overview.py [--out DIR] [--screenshot FILE]     (make test-browser)

Not part of pytest's collection (it needs chromium). The self-test is a script this check adds
to a copy of the page (hidden, beside index.html so its links resolve), never to the page itself:
it records errors and console.error from the first line of <head>, then after the load event
sorts and filters and writes what it saw as JSON into the DOM, which --dump-dom prints.
Exit status 0 when every check holds, 1 otherwise (each failure one line).
"""

from __future__ import annotations

import argparse
import html
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from test_overview import _synthetic_rows  # noqa: E402

from impercept.report.overview import write_overview  # noqa: E402

CATCH = """<script>window.__errors=[];window.addEventListener('error',function(e){
window.__errors.push(String(e.message||e));});(function(){var ce=console.error;console.error=function(){
window.__errors.push(Array.prototype.join.call(arguments,' '));ce.apply(console,arguments);};})();</script>"""

SELFTEST = "<script>" + (Path(__file__).with_name("selftest.js")).read_text(encoding="utf-8") + "</script>"


def chromium() -> str:
    for name in ("chromium", "chromium-browser", "google-chrome"):
        found = shutil.which(name)
        if found:
            return found
    sys.exit("check_overview: chromium is not installed (apt-get install -y chromium)")


def _browser(args: list[str], profile: Path) -> subprocess.CompletedProcess[str]:
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--no-first-run", "--disable-extensions",
             "--disable-background-networking", f"--user-data-dir={profile}"]  # fmt: skip
    flags.append("--enable-logging=stderr")  # console messages and uncaught errors, one line each
    cmd = [chromium(), *flags, "--v=0", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)


def selftest(index: Path, profile: Path, expect: dict[str, object]) -> tuple[dict[str, object], float, str]:
    """Run the self-test on a copy of ``index``; (result, wall seconds, chromium's stderr)."""
    page = index.read_text(encoding="utf-8")
    script = SELFTEST
    for key, value in sorted(expect.items(), key=lambda kv: -len(kv[0])):  # EXPECT_STATUS_COUNT first
        script = script.replace(key, json.dumps(value))
    page = page.replace("<head>", "<head>" + CATCH, 1).replace("</body>", script + "</body>", 1)
    copy = index.with_name(".selftest-index.html")
    copy.write_text(page, encoding="utf-8")
    try:
        t0 = time.perf_counter()
        done = _browser(["--virtual-time-budget=10000", "--dump-dom", copy.as_uri()], profile)
        wall = time.perf_counter() - t0
    finally:
        copy.unlink(missing_ok=True)
    m = re.search(r'<pre id="selftest-result">(.*?)</pre>', done.stdout, re.S)
    if m is None:
        return (
            {"errors": [f"no self-test result (chromium exit {done.returncode})"], "checks": {}},
            wall,
            done.stderr,
        )
    return json.loads(html.unescape(m.group(1))), wall, done.stderr


def console_errors(stderr: str) -> list[str]:
    """Chromium's log lines for page console messages that are errors or uncaught exceptions."""
    return [ln for ln in stderr.splitlines() if "CONSOLE" in ln and ("Uncaught" in ln or "Error" in ln)]


def build_results(out: Path) -> None:
    """Analyse the sample logs (and the shared real demonstrations, one of which fails) into ``out``."""
    logs = [ROOT / "sample_logs" / "weighing-machine.csv", ROOT / "sample_logs" / "mousepad-sponge.csv"]
    real = ROOT.parent / "shared" / "data" / "real-demos"
    if real.is_dir():
        logs.append(real)
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    subprocess.run(
        [sys.executable, "-m", "impercept.cli", "analyze", *map(str, logs), "-o", str(out), "-q"],
        env=env,
        check=False,
    )  # fmt: skip  (a failed log is expected: wiping-fender-2)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", type=Path, help="A results folder (default: analyse the sample logs into a temporary one)."
    )
    ap.add_argument("--screenshot", type=Path, default=Path(tempfile.gettempdir()) / "impercept-overview.png")
    ap.add_argument("--rows", type=int, default=1000, help="Rows of the synthetic page that is timed.")
    args = ap.parse_args()
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        out = args.out or tmp / "results"
        if args.out is None:
            build_results(out)
        index = write_overview(out)
        text = index.read_text(encoding="utf-8")
        n_rows = text.count("<tr data-q=")
        statuses = re.findall(r'<tr data-q="[^"]*" data-status="([^"]*)"', text)
        failed = statuses.count("failed")
        expect = {"EXPECT_ROWS": n_rows, "EXPECT_STATUS": "failed" if failed else "ok",
                  "EXPECT_STATUS_COUNT": failed or statuses.count("ok"),
                  "EXPECT_STRIPS": statuses.count("ok") + statuses.count("skipped")}  # fmt: skip
        result, wall, stderr = selftest(index, tmp / "profile", expect)
        errors = [*result.get("errors", []), *console_errors(stderr)]  # type: ignore[misc]
        failures += [f"console error: {e}" for e in errors]
        for name, ok in dict(result.get("checks", {})).items():  # type: ignore[call-overload]
            print(f"  {name}: {'ok' if ok else 'FAILED'}")
            if not ok:
                failures.append(f"{index}: {name} failed")
        if not result.get("checks"):
            failures.append(f"{index}: the self-test did not run")
        dcl, load, sort = (float(result.get(k, 0)) for k in ("dom_content_loaded_ms", "load_ms", "sort_ms"))  # type: ignore[arg-type]
        print(f"{index}: {result.get('rows')} rows, DOMContentLoaded {dcl:.0f} ms, load {load:.0f} ms, "
              f"sort {sort:.1f} ms, chromium run {wall:.2f} s")  # fmt: skip
        args.screenshot.parent.mkdir(parents=True, exist_ok=True)
        shot = _browser([f"--screenshot={args.screenshot}", "--window-size=1500,1000", "--hide-scrollbars",
                         index.as_uri()], tmp / "profile")  # fmt: skip
        if not args.screenshot.is_file():
            failures.append(f"no screenshot written ({shot.returncode}): {shot.stderr[-300:]}")
        else:
            print(f"screenshot: {args.screenshot} (look at it)")
        # a 1,000-row page against an empty one, same browser, side by side
        big_dir = tmp / "big"
        big_dir.mkdir()
        big = write_overview(big_dir, _synthetic_rows(args.rows))
        (tmp / "empty").mkdir()
        empty = write_overview(tmp / "empty", [])
        timings = {}
        for name, page in (("empty", empty), (f"{args.rows} rows", big)):
            rows = page.read_text(encoding="utf-8").count("<tr data-q=")
            exp = {"EXPECT_ROWS": rows, "EXPECT_STATUS": "", "EXPECT_STATUS_COUNT": 0, "EXPECT_STRIPS": rows}
            res, wall_s, err = selftest(page, tmp / "profile", exp)
            failures += [
                f"{name}: console error: {e}" for e in [*res.get("errors", []), *console_errors(err)]
            ]  # type: ignore[misc]
            if name != "empty":
                failures += [f"{name}: {k} failed" for k, ok in dict(res.get("checks", {})).items() if not ok]  # type: ignore[call-overload]
            keys = ("dom_content_loaded_ms", "load_ms", "sort_ms")
            timings[name] = (*(float(res.get(k, 0)) for k in keys), wall_s, page.stat().st_size)  # type: ignore[arg-type]
        print("page | DOMContentLoaded ms | load ms | sort by samples ms | chromium run s | size kB")
        for name, (dcl, load, sort, wall_s, size) in timings.items():
            print(f"{name} | {dcl:.0f} | {load:.0f} | {sort:.1f} | {wall_s:.2f} | {size / 1000:.0f}")
    for f in failures:
        print(f"check_overview: {f}", file=sys.stderr)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
