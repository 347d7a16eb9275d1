#!/usr/bin/env python3
"""Open report.html pages in headless Chromium and check what a user sees.

    tools/browser_check.py [--install] [--screenshot OUT.png] DIR [DIR ...]

For each render folder DIR (with report.json and report.html), Chromium
(Debian's `chromium`; `--install` runs `apt-get install -y chromium` when it
is missing) loads the page from disk with the network off, and the check
fails unless:

- the page logs no console error and no JavaScript exception;
- it asks for nothing on the network (Chromium's net log shows no request
  from the page other than `file:` and `data:` URLs, and the HTML holds no
  `http:`/`https:` reference);
- after the script ran (`--dump-dom`), the fold-margin plot holds one point
  per frame of report.json, and exactly the frames report.json lists as
  refused carry the `refused` class, in every per-frame plot; with a
  `shape_space` in report.json, the shape-space plots too;
- clicking a fold-margin point shows that frame's PNG in the viewer (a
  copy of the page, report.check.html, removed afterwards, clicks the
  first written frame's point and the first refused frame's point and
  records what the viewer shows), and that PNG exists.

It writes a screenshot (DIR/report.png, or --screenshot for the first DIR).

`--check-page DIR/check.html` (repeatable) checks a page of `tubemorph
check`: no console error, nothing fetched (images are embedded data URIs),
one `maxdev` point per frame row of its table, and the frames marked
`regressed` in the plots equal the table's regressed rows, and `--regressed
3,4` (in order with the pages) says which frames those must be. Screenshot
beside it (check.png).
Standard library only.
"""

import argparse
import html
import html.parser
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile


def chromium(install):
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    if not install:
        sys.exit("browser_check: chromium is not installed (run with --install, or apt-get install -y chromium)")
    subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True,
                   stdout=subprocess.DEVNULL)
    path = shutil.which("chromium")
    if not path:
        sys.exit("browser_check: apt-get installed chromium but it is not on PATH")
    return path


class Points(html.parser.HTMLParser):
    """Collects (classes, data-frame) of every <circle>, and every src/href."""

    def __init__(self):
        super().__init__()
        self.circles = []
        self.refs = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "circle":
            self.circles.append((set((a.get("class") or "").split()), a.get("data-frame")))
        for k in ("src", "href"):
            if a.get(k):
                self.refs.append(a[k])


def page_requests(net_log):
    """URLs the page (not the browser itself) asked for outside file:, from
    Chromium's net log: URL_REQUEST_START_JOB events keyed to a file:// page."""
    try:
        text = open(net_log, errors="replace").read()
    except OSError:
        return ["(no net log written)"]
    try:
        d = json.loads(text)
    except ValueError:
        # A log the browser did not close: close it.
        try:
            d = json.loads(text.rstrip().rstrip(",") + "]}")
        except ValueError:
            return ["(net log unreadable)"]
    start = d["constants"]["logEventTypes"].get("URL_REQUEST_START_JOB")
    urls = set()
    for e in d.get("events", []):
        p = e.get("params") or {}
        if e.get("type") == start and "file://" in str(p.get("network_isolation_key", "")):
            u = p.get("url", "")
            if not u.startswith(("file:", "data:")):
                urls.add(u)
    return sorted(urls)


def run(browser, args, profile):
    base = [browser, "--headless", "--disable-gpu", "--no-sandbox", "--no-first-run",
            "--no-default-browser-check", "--disable-extensions", "--disable-sync",
            "--disable-background-networking", "--disable-component-update",
            "--user-data-dir=" + profile, "--enable-logging=stderr", "--v=0",
            # Nothing may come from the network: every non-file host fails.
            "--host-resolver-rules=MAP * ~NOTFOUND", "--proxy-server=127.0.0.1:9",
            "--allow-file-access-from-files"]
    return subprocess.run(base + args, capture_output=True, text=True, timeout=120)


def check(browser, folder, shot):
    folder = os.path.abspath(folder)
    page = os.path.join(folder, "report.html")
    report = json.load(open(os.path.join(folder, "report.json")))
    text = open(page, encoding="utf-8").read()
    errors = []
    for bad in ("http:", "https:", "//cdn"):
        if bad in text:
            errors.append(f"the page mentions {bad!r}")
    url = "file://" + page
    with tempfile.TemporaryDirectory() as profile:
        net = os.path.join(profile, "net.json")
        dom = run(browser, ["--log-net-log=" + net, "--dump-dom", url], profile)
        for u in page_requests(net):
            errors.append("network request: " + u)
    if dom.returncode != 0:
        errors.append(f"chromium --dump-dom exited {dom.returncode}: {dom.stderr[-500:]}")
    log = dom.stderr
    for line in log.splitlines():
        if "CONSOLE" in line and ("ERROR" in line or "Uncaught" in line):
            errors.append("console: " + line.strip())
        if "Uncaught" in line:
            errors.append("exception: " + line.strip())
        for m in re.finditer(r"(https?://[^\s\"')]+)", line):
            errors.append("network request logged: " + m.group(1))
    p = Points()
    p.feed(dom.stdout)
    frames = [f["frame"] for f in report["frames"]]
    refused = sorted(report.get("refused_frames", []))
    series = ["margin", "worst-at"]
    if any(f.get("new_self_intersecting_faces") is not None for f in report["frames"]):
        series.append("faces")
    if isinstance(report.get("shape_space"), dict) and "embedding" in report["shape_space"]:
        series += ["shape", "shape-dist"]
    for s in series:
        got = [int(fr) for cls, fr in p.circles if s in cls and "pt" in cls]
        if got != frames:
            errors.append(f"{s}: points for frames {got}, want {frames}")
        marked = sorted(int(fr) for cls, fr in p.circles if s in cls and "refused" in cls)
        if marked != refused:
            errors.append(f"{s}: refused marks on {marked}, want {refused}")
    for ref in p.refs:
        if re.match(r"^[a-z]+:", ref) and not ref.startswith("file:"):
            errors.append(f"reference to {ref}")
        elif not ref.startswith("#") and not os.path.exists(os.path.join(folder, ref)):
            errors.append(f"reference to a missing file {ref}")
    # Clicks: a copy of the page that clicks two points and writes down what
    # the viewer then shows.
    written = [k for k in frames if k not in refused]
    probe = os.path.join(folder, "report.check.html")
    clicks = """<script>
(function(){var out=[];
function click(k){var e=document.querySelector('circle.pt.margin[data-frame="'+k+'"]');
 if(!e){out.push(k+'|missing');return;}
 e.dispatchEvent(new MouseEvent('click',{bubbles:true}));
 var img=document.getElementById('viewer-img');
 out.push(k+'|'+(img.getAttribute('src')||'')+'|'+img.style.display+'|'+document.getElementById('viewer-cap').textContent);}
%s
var pre=document.createElement('pre');pre.id='click-probe';pre.textContent=out.join('\\n');document.body.appendChild(pre);})();
</script></body>""" % "".join(f"click({k});" for k in (written[:1] + refused[:1]))
    try:
        with open(probe, "w", encoding="utf-8") as f:
            f.write(text.replace("</body>", clicks, 1))
        with tempfile.TemporaryDirectory() as profile:
            pr = run(browser, ["--dump-dom", "file://" + probe], profile)
    finally:
        os.remove(probe)
    m = re.search(r'<pre id="click-probe">(.*?)</pre>', pr.stdout, re.S)
    if not m:
        errors.append("the click probe did not run: " + pr.stderr[-300:])
    else:
        png_prefix = "data-png-prefix=\"frames/" in dom.stdout
        for line in html.unescape(m.group(1)).splitlines():
            k, *rest = line.split("|")
            k = int(k)
            if rest == ["missing"]:
                errors.append(f"frame {k}: no fold-margin point to click")
            elif k in refused:
                if rest[0] or "refused" not in rest[2]:
                    errors.append(f"refused frame {k}: the viewer shows {rest}")
            elif png_prefix:
                want = f"frames/{report['scene']}.{k:04d}.png"
                if rest[0] != want or rest[1] != "block":
                    errors.append(f"frame {k}: clicking shows {rest}, want {want}")
        for line in pr.stderr.splitlines():
            if "CONSOLE" in line and ("ERROR" in line or "Uncaught" in line):
                errors.append("console (clicks): " + line.strip())
    if "data-png-prefix=\"frames/" in dom.stdout:
        for k in frames:
            if k in refused:
                continue
            png = os.path.join(folder, "frames", f"{report['scene']}.{k:04d}.png")
            if not os.path.exists(png):
                errors.append(f"frame {k}: its PNG {png} is missing")
    with tempfile.TemporaryDirectory() as profile:
        s = run(browser, ["--screenshot=" + shot, "--window-size=820,2600",
                          "--hide-scrollbars", url], profile)
    if s.returncode != 0 or not os.path.exists(shot):
        errors.append(f"no screenshot: {s.stderr[-500:]}")
    n_points = sum(1 for cls, _ in p.circles if "pt" in cls)
    return errors, n_points, len(frames), refused


class Rows(html.parser.HTMLParser):
    """Frame rows of check.html's table: (data-frame, regressed?)."""

    def __init__(self):
        super().__init__()
        self.rows = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "tr" and a.get("data-frame"):
            self.rows.append((int(a["data-frame"]), "regressed" in (a.get("class") or "")))


def check_page(browser, page, want_regressed):
    page = os.path.abspath(page)
    text = open(page, encoding="utf-8").read()
    errors = []
    for bad in ("http:", "https:", "//cdn"):
        if bad in text:
            errors.append(f"the page mentions {bad!r}")
    with tempfile.TemporaryDirectory() as profile:
        net = os.path.join(profile, "net.json")
        dom = run(browser, ["--log-net-log=" + net, "--dump-dom", "file://" + page], profile)
        for u in page_requests(net):
            errors.append("network request: " + u)
    for line in dom.stderr.splitlines():
        if "CONSOLE" in line and ("ERROR" in line or "Uncaught" in line):
            errors.append("console: " + line.strip())
    p, r = Points(), Rows()
    p.feed(dom.stdout)
    r.feed(dom.stdout)
    frames = [k for k, _ in r.rows]
    regressed = [k for k, bad in r.rows if bad]
    for s in ("maxdev", "rmsdev"):
        got = [int(fr) for cls, fr in p.circles if s in cls]
        if got and got != frames:
            errors.append(f"{s}: points for frames {got}, want {frames}")
        marked = [int(fr) for cls, fr in p.circles if s in cls and "regressed" in cls]
        if got and marked != regressed:
            errors.append(f"{s}: regressed marks on {marked}, table says {regressed}")
    if want_regressed is not None and regressed != want_regressed:
        errors.append(f"regressed frames {regressed}, want {want_regressed}")
    for ref in p.refs:
        if not ref.startswith("data:image/png;base64,") and not ref.startswith("#"):
            errors.append(f"reference to {ref[:80]}")
    shot = os.path.splitext(page)[0] + ".png"
    with tempfile.TemporaryDirectory() as profile:
        sh = run(browser, ["--screenshot=" + shot, "--window-size=820,1600",
                           "--hide-scrollbars", "file://" + page], profile)
    if sh.returncode != 0 or not os.path.exists(shot):
        errors.append("no screenshot")
    return errors, len(frames), regressed, shot


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dirs", nargs="*")
    ap.add_argument("--check-page", action="append", default=[])
    ap.add_argument("--regressed", action="append", default=[])
    ap.add_argument("--install", action="store_true")
    ap.add_argument("--screenshot")
    a = ap.parse_args()
    browser = chromium(a.install)
    failed = False
    for i, d in enumerate(a.dirs):
        shot = a.screenshot if (a.screenshot and i == 0) else os.path.join(d, "report.png")
        errors, n_points, n_frames, refused = check(browser, d, shot)
        if errors:
            failed = True
            print(f"browser_check: {d}/report.html: FAIL", file=sys.stderr)
            for e in errors:
                print("  " + e, file=sys.stderr)
        else:
            print(f"browser_check: {d}/report.html: ok ({n_frames} frames, {n_points} points, "
                  f"refused {refused or 'none'}, screenshot {shot})")
    for i, page in enumerate(a.check_page):
        want = None
        if i < len(a.regressed):
            want = [int(x) for x in a.regressed[i].split(",") if x]
        errors, n, regressed, shot = check_page(browser, page, want)
        if errors:
            failed = True
            print(f"browser_check: {page}: FAIL", file=sys.stderr)
            for e in errors:
                print("  " + e, file=sys.stderr)
        else:
            print(f"browser_check: {page}: ok ({n} frames, regressed {regressed or 'none'}, screenshot {shot})")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
