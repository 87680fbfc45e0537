#!/usr/bin/env bash
# scripts/report on a tiny real sweep (Brockett, a grid of 2 points, 4 trials each, evaluations,
# a trace per point and max_segment_time low enough that a lane may fail): the page has one table
# row per grid point with mean +- sd of every numeric column, the failure section listing every
# failed learner, at least one inline PNG and no external URL; bad input exits 2 naming the file.
# /usr/bin/chromium (scripts/install-deps.sh) then loads the page headless: no console message, no other file
# loaded, a non-trivial screenshot.
# Usage: report_test.sh HYBRIDLEARN WORKDIR
set -euo pipefail
hl=$1 work=$2
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
report=$here/../../scripts/report
rm -rf "$work" && mkdir -p "$work"

cat >"$work/tiny.toml" <<'EOF'
name = "report-test"
seed = 3
trials = 4
[system]
name = "brockett"
[learner]
max_hits = 3000
post_convergence_hits = 500
eval_hits = 500
evaluate_every = 250
target_rate = 0.3
max_segment_time = 2
[grid]
"system.boundaries" = [4, 6]
[output]
traces = [0, 4]
EOF
"$hl" sweep "$work/tiny.toml" --out "$work/sweep" --quiet >/dev/null 2>"$work/sweep.err" || {
  cat "$work/sweep.err"; exit 1; }
"$report" "$work/sweep"
page=$work/sweep/report.html
test -s "$page"

/usr/bin/python3 - "$page" "$work/sweep/results.csv" <<'EOF'
import base64, csv, re, sys
from html.parser import HTMLParser

page, results = sys.argv[1], sys.argv[2]
text = open(page, encoding="utf-8").read()
with open(results, newline="") as f:
    rows = list(csv.DictReader(f))
header = list(rows[0].keys())


class Page(HTMLParser):
    def __init__(self):
        super().__init__()
        self.stack, self.sections, self.point_rows, self.imgs, self.urls = [], {}, 0, [], []
        self.section = None
        self.ths = []
        self.in_th = False
        self.scripts = 0

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.section = a.get("id")
            self.sections[self.section] = ""
        if tag == "tr" and a.get("class") == "point" and self.section == "points":
            self.point_rows += 1
        if tag == "th" and self.section == "points":
            self.in_th = True
            self.ths.append("")
        if tag == "img":
            self.imgs.append(a.get("src", ""))
        if tag == "script":
            self.scripts += 1
        for k in ("src", "href"):
            if k in a:
                self.urls.append(a[k])

    def handle_endtag(self, tag):
        if tag == "th":
            self.in_th = False

    def handle_data(self, data):
        if self.section:
            self.sections[self.section] += data
        if self.in_th:
            self.ths[-1] += data


p = Page()
p.feed(text)
fail = lambda msg: sys.exit(f"report_test: FAIL: {msg}")

points = sorted({r["point"] for r in rows})
if len(points) != 2:
    fail(f"the test sweep should have 2 grid points, results.csv has {len(points)}")
if p.point_rows != len(points):
    fail(f"{p.point_rows} table rows for {len(points)} grid points")
if "\u00b1" not in p.sections.get("points", ""):
    fail("no '\u00b1' in the grid points' table")
# Every numeric results column with a value is a column of the table; the others are named below it.
identity = {"learner", "point", "trial", "seed", "status", "failure", "system.boundaries"}
for c in header:
    if c in identity:
        continue
    vals = [r[c] for r in rows if r[c] != ""]
    numeric = all(re.fullmatch(r"[-+0-9.eEnaif]+", v) for v in vals)
    if vals and numeric and c not in p.ths:
        fail(f"numeric column {c} is not in the table")
    if not vals and c not in p.sections["points"]:
        fail(f"empty column {c} is not named")
if "failures" not in p.sections:
    fail("no failure section")
failed = [r for r in rows if r["status"] == "failed"]
if f"Failures ({len(failed)})" not in p.sections["failures"]:
    fail(f"the failure section does not count {len(failed)} failures")
for r in failed:
    if r["failure"] not in p.sections["failures"] or r["seed"] not in p.sections["failures"]:
        fail(f"learner {r['learner']}'s failure ({r['failure']}) is not listed")
pngs = [s for s in p.imgs if s.startswith("data:image/png;base64,")]
if not pngs:
    fail("no inline PNG figure")
for s in pngs:
    if not base64.b64decode(s.split(",", 1)[1]).startswith(b"\x89PNG\r\n\x1a\n"):
        fail("an inline figure is not a PNG")
if len(pngs) < 2:
    fail("no learning curve although the sweep wrote traces")
if re.search(r"https?://", text, re.I):
    fail("the page names an http(s) URL")
if p.scripts:
    fail("the page has a script")
bad = [u for u in p.urls if not u.startswith(("data:", "#"))]
if bad:
    fail(f"the page refers to other files: {bad[:3]}")
for field in ("version", "git commit", "SIMD target", "threads", "machine", "wall time", "status", "config hash"):
    if field not in text:
        fail(f"the header has no '{field}'")
print(f"page: {len(points)} grid points, {len(failed)} failed, {len(pngs)} figures, {len(text)} bytes")
EOF

# Bad input: exit 2, the message naming the file.
mkdir -p "$work/nothing"
set +e
msg=$("$report" "$work/nothing" 2>&1); rc=$?
set -e
[[ $rc == 2 && $msg == *"$work/nothing/results.csv"* ]] || { echo "FAIL: no results.csv: rc $rc, '$msg'"; exit 1; }
mkdir -p "$work/torn" && cp "$work/sweep/manifest.json" "$work/torn/"
{ head -3 "$work/sweep/results.csv"; head -4 "$work/sweep/results.csv" | tail -1 | cut -d, -f1-9; } >"$work/torn/results.csv"
set +e
msg=$("$report" "$work/torn" 2>&1); rc=$?
set -e
[[ $rc == 2 && $msg == *"$work/torn/results.csv"*"malformed"* ]] || { echo "FAIL: torn row: rc $rc, '$msg'"; exit 1; }

if [[ -x /usr/bin/chromium ]]; then
  shot=$work/screenshot.png
  rc=0
  timeout 60 /usr/bin/chromium --headless=new --no-sandbox --disable-gpu --no-first-run \
    --user-data-dir="$work/chromium-profile" --enable-logging=stderr --v=1 \
    --screenshot="$shot" --window-size=1200,1600 "file://$page" >"$work/chromium.out" 2>"$work/chromium.err" || rc=$?
  [[ $rc == 0 ]] || { tail -20 "$work/chromium.err"; echo "FAIL: chromium exited $rc"; exit 1; }
  # Console messages (console.*, uncaught exceptions) appear as "...:CONSOLE..." lines; the page has
  # no script, so any is a failure. A self-contained page loads no file but itself.
  if grep -E ':CONSOLE|Uncaught' "$work/chromium.err"; then echo "FAIL: console messages"; exit 1; fi
  others=$(grep -o 'FileURLLoader::Start: .*' "$work/chromium.err" | grep -vF "file://$page" || true)
  [[ -z $others ]] || { echo "FAIL: the page loaded other files: $others"; exit 1; }
  /usr/bin/python3 - "$shot" <<'EOF'
import os, sys
shot = sys.argv[1]
if not os.path.isfile(shot) or os.path.getsize(shot) < 20000:
    sys.exit(f"FAIL: screenshot {shot} missing or trivial")
with open(shot, "rb") as f:
    if not f.read(8).startswith(b"\x89PNG"):
        sys.exit("FAIL: the screenshot is not a PNG")
print(f"browser: no console message, screenshot {os.path.getsize(shot)} bytes")
EOF
else
  # scripts/install-deps.sh installs it: a missing browser is a failed set-up, not a skip.
  echo "FAIL: no /usr/bin/chromium (scripts/install-deps.sh installs Debian's chromium)"
  exit 1
fi
echo "PASS (report)"
