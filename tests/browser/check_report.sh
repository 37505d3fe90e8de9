#!/usr/bin/env bash
# Loads the reports of `frictionlab run` in a real headless browser
# (Debian's chromium): every plot present and drawn with a non-zero size,
# no console errors, the verdict within the first screen (1400x900),
# warnings styled, the index's thumbnails loaded, and screenshots of each
# page (whole, and its first screen) in target/browser-shots/.
#
#   tests/browser/check_report.sh [FRICTIONLAB_BINARY]
#
# The binary defaults to target/debug/frictionlab (built by `cargo test`).
# Installs chromium with apt-get when it is missing; fails if it cannot.
set -euo pipefail
cd "$(dirname "$0")/../.."
bin=${1:-target/debug/frictionlab}
[ -x "$bin" ] || { echo "check_report: no binary at $bin (run cargo test or cargo build first)" >&2; exit 1; }

if ! command -v chromium >/dev/null 2>&1; then
  echo "check_report: installing Debian's chromium" >&2
  sudo=""
  [ "$(id -u)" = 0 ] || sudo="sudo"
  if ! { $sudo apt-get update -qq && DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq chromium >/dev/null; }; then
    echo "check_report: cannot install chromium (apt-get failed); the browser check cannot run" >&2
    exit 1
  fi
fi

work=$(mktemp -d)
server=""
cleanup() { [ -n "$server" ] && kill "$server" 2>/dev/null || true; rm -rf "$work"; }
trap cleanup EXIT

"$bin" run --out-dir "$work/report" --models-dir "$work/models" >"$work/run.log"
cat "$work/run.log"

# Serve over HTTP so that the checking page may look into the report's
# document (file:// pages are cross-origin to each other).
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])')
python3 -m http.server "$port" --bind 127.0.0.1 --directory "$work" >/dev/null 2>&1 &
server=$!
for _ in $(seq 50); do
  python3 -c "import urllib.request; urllib.request.urlopen('http://127.0.0.1:$port/')" 2>/dev/null && break
  sleep 0.1
done

chrome() {
  chromium --headless=new --no-sandbox --disable-gpu --no-first-run \
    --disable-background-networking --user-data-dir="$work/profile" "$@"
}

# Screenshots stay here after the check (CI keeps them).
shots=${SHOTS_DIR:-target/browser-shots}
mkdir -p "$shots"

status=0
pages=$(cd "$work" && ls report/*/report.html)
[ -n "$pages" ] || { echo "check_report: run wrote no reports" >&2; exit 1; }
for page in $pages report/index.html; do
  name=$(echo "$page" | tr '/' '_')
  # The checking page: loads the report in a frame and writes what it found.
  cat >"$work/check_$name" <<HTML
<!DOCTYPE html><html><body><pre id="result">pending</pre>
<iframe id="f" src="/$page" style="width:1400px;height:900px;border:0"></iframe>
<script>
const out = document.getElementById('result');
const frame = document.getElementById('f');
const errors = [];
frame.addEventListener('load', () => {
  const w = frame.contentWindow, d = frame.contentDocument;
  w.addEventListener('error', e => errors.push(String(e.message)));
  const figures = [...d.querySelectorAll('figure.plot')].map(f => {
    const svg = f.querySelector('svg');
    const box = svg ? svg.getBoundingClientRect() : {width: 0, height: 0};
    const marks = svg ? svg.querySelectorAll('polyline, path, circle, polygon, rect').length : 0;
    return {id: f.id, width: Math.round(box.width), height: Math.round(box.height), marks};
  });
  const broken = [...d.querySelectorAll('a[href]')].map(a => a.getAttribute('href'))
    .filter(h => !h.includes(':'));
  const v = d.getElementById('verdict');
  const vbox = v ? v.getBoundingClientRect() : null;
  const verdict = v ? {top: Math.round(vbox.top), grade: v.className,
    heading: Math.round(v.querySelector('h2').getBoundingClientRect().bottom)} : null;
  const warnings = [...d.querySelectorAll('ul#warnings li')].map(li =>
    w.getComputedStyle(li).backgroundColor);
  const images = [...d.querySelectorAll('img')].map(i => ({src: i.getAttribute('src'),
    loaded: i.complete && i.naturalWidth > 0}));
  out.textContent = 'RESULT ' + JSON.stringify({title: d.title, figures, links: broken, errors,
    verdict, warnings, images});
});
</script></body></html>
HTML
  chrome --virtual-time-budget=15000 --enable-logging=stderr --v=0 \
    --dump-dom "http://127.0.0.1:$port/check_$name" >"$work/dom_$name" 2>"$work/log_$name" || true
  result=$(python3 -c '
import html, re, sys
m = re.search(r"<pre id=\"result\">RESULT (.*?)</pre>", open(sys.argv[1]).read(), re.S)
print(html.unescape(m.group(1)) if m else "")' "$work/dom_$name")
  if [ -z "$result" ]; then
    echo "check_report: $page: the checking page did not finish" >&2
    status=1
    continue
  fi
  # Console errors of either page (chromium logs them as CONSOLE lines).
  console=$(grep -i 'CONSOLE' "$work/log_$name" | grep -iE 'error|uncaught' || true)
  chrome --screenshot="$work/shot_$name.png" --window-size=1400,3000 \
    "http://127.0.0.1:$port/$page" >/dev/null 2>&1 || true
  # What a reader sees first (1400x900), kept with the whole page.
  chrome --screenshot="$shots/first_$name.png" --window-size=1400,900 \
    "http://127.0.0.1:$port/$page" >/dev/null 2>&1 || true
  cp "$work/shot_$name.png" "$shots/page_$name.png" 2>/dev/null || true
  if ! RESULT="$result" CONSOLE="$console" PAGE="$page" SHOT="$work/shot_$name.png" SERVE="$work" python3 - <<'PY'
import json, os, sys
page = os.environ["PAGE"]
r = json.loads(os.environ["RESULT"])
problems = []
if os.environ["CONSOLE"].strip():
    problems.append("console errors:\n" + os.environ["CONSOLE"])
if r["errors"]:
    problems.append(f"script errors: {r['errors']}")
base = os.path.dirname(os.path.join(os.environ["SERVE"], page))
for href in r["links"]:
    if not os.path.exists(os.path.join(base, href)):
        problems.append(f"broken link {href}")
for bg in r["warnings"]:
    if bg in ("", "rgba(0, 0, 0, 0)", "transparent"):
        problems.append("a warning without its style")
if page.endswith("index.html"):
    if not r["links"]:
        problems.append("the index links to no report")
    if not r["images"] or not all(i["loaded"] for i in r["images"]):
        problems.append(f"thumbnails missing or not loaded: {r['images']}")
else:
    v = r["verdict"]
    if v is None:
        problems.append("no verdict block")
    elif v["top"] > 200 or v["heading"] > 900:
        problems.append(f"the verdict is not within the first screen (1400x900): {v}")
if not page.endswith("index.html"):
    want = ["fig14_displacement", "fig14_velocity", "fig14_acceleration", "fig15_phase_block",
            "fig16_characteristic", "fig19_displacement", "fig19_velocity"]
    ids = [f["id"] for f in r["figures"]]
    for w in want:
        if w not in ids:
            problems.append(f"plot {w} missing")
    for f in r["figures"]:
        if f["width"] < 300 or f["height"] < 150 or f["marks"] < 5:
            problems.append(f"plot {f['id']} not drawn: {f}")
shot = os.environ["SHOT"]
if not os.path.exists(shot) or os.path.getsize(shot) < 10_000:
    problems.append("no screenshot")
else:
    with open(shot, "rb") as fh:
        if fh.read(8) != b"\x89PNG\r\n\x1a\n":
            problems.append("the screenshot is not a PNG")
if problems:
    print(f"check_report: {page}: FAIL\n  " + "\n  ".join(problems), file=sys.stderr)
    sys.exit(1)
print(f"check_report: {page}: {len(r['figures'])} plots drawn, {len(r['links'])} local links, "
      f"verdict {r['verdict']}, {len(r['warnings'])} styled warnings, {len(r['images'])} thumbnails, "
      f"no console errors, screenshot {os.path.getsize(shot)} bytes")
PY
  then
    status=1
  fi
done
exit $status
