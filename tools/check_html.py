#!/usr/bin/env python3
"""Open every page of the built book in headless Chromium, offline, and check it.

    python tools/check_html.py [--html-dir book/_build/html] [--screenshot PATH]

``make check-html`` runs this after installing Debian's ``chromium`` and
``chromium-driver``.  The HTML directory is served by a ``http.server`` on a free
port of 127.0.0.1 (started and stopped here), and one headless Chromium, driven by
Selenium through ``/usr/bin/chromedriver`` (given explicitly, so Selenium Manager
never runs or downloads anything), opens every page in turn.  The browser cannot
reach anything but localhost: a fresh profile, background networking, sync,
component updates and QUIC off, every host name except 127.0.0.1/localhost mapped
to "not found", and all other traffic sent to a closed local proxy port.  Every
request the page attempts is recorded from the DevTools performance log.

For every page:

* every ``<img>`` has loaded with ``naturalWidth`` and ``naturalHeight`` > 0;
* MathJax has finished (``MathJax.startup.promise``); a page with math
  (``span.math`` / ``div.math``) has each of them rendered as ``mjx-container``,
  no MathJax TeX error (``mjx-merror``), and no ``$$``, ``\\(``, ``\\[``,
  ``\\begin{`` or ``$..\\cmd..$`` TeX is left as plain text outside code;
* no SEVERE entry in the browser console log;
* no request to any non-local address (a URL whose host is not 127.0.0.1 or
  localhost; ``data:`` and ``blob:`` are not requests), no local request that
  failed or answered >= 400 (seen by the browser or by the server);
* every internal link (``<a href>`` to a page of the book, with or without a
  ``#fragment``) resolves: the file exists and the fragment is an ``id`` (or
  ``<a name>``) of the target page's rendered DOM.

A screenshot (1280 px wide, the top of the page up to ``--screenshot-max-height``)
of the first chapter after the introduction -- the ``next`` link of ``intro.html``
-- goes to ``<html-dir>/../screenshot.png`` (``book/_build/screenshot.png``).

Prints a summary and exits 1 listing every failure; 2 when it cannot run at all
(no HTML, no Selenium, no browser).
"""

from __future__ import annotations

import argparse
import base64
import functools
import json
import os
import re
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
from collections import defaultdict
from html.parser import HTMLParser
from http.server import SimpleHTTPRequestHandler, ThreadingHTTPServer
from pathlib import Path
from urllib.parse import unquote, urlsplit

REPO = Path(__file__).resolve().parent.parent
DEFAULT_HTML = REPO / "book" / "_build" / "html"
CHROMIUM = "/usr/bin/chromium"
CHROMEDRIVER = "/usr/bin/chromedriver"
WIDTH, HEIGHT = 1280, 1024
LOCAL_HOSTS = {"127.0.0.1", "localhost", "::1"}
# browser-internal schemes: never a network request
INTERNAL_SCHEMES = {"data", "blob", "about", "chrome", "chrome-error", "devtools", "javascript"}
# directories of the build that hold assets, templates and sources, not pages
NOT_PAGES = {"_static", "_sources", "_images", "_downloads"}


class CheckError(Exception):
    """The check cannot run at all (exit status 2)."""


# --------------------------------------------------------------------------- server
class _Handler(SimpleHTTPRequestHandler):
    def do_GET(self):
        # Chromium asks for /favicon.ico at the server root when a page names no icon;
        # that root is not the book's (it may be served under a sub-path), so a missing
        # one is "no content" rather than a failure.  An icon a page names is checked.
        if self.path.split("?")[0] == "/favicon.ico" and not Path(self.translate_path("/favicon.ico")).exists():
            self.send_response(204)
            self.end_headers()
            return
        super().do_GET()

    def log_message(self, format, *args):  # noqa: A002 - quiet
        pass

    def log_request(self, code="-", size="-"):
        try:
            status = int(code)
        except (TypeError, ValueError):
            status = 0
        with self.server.lock:
            self.server.log.append((self.path, status))


class Server:
    """``http.server`` for one directory on a free port of 127.0.0.1, in a thread."""

    def __init__(self, directory: Path):
        handler = functools.partial(_Handler, directory=str(directory))
        self.httpd = ThreadingHTTPServer(("127.0.0.1", 0), handler)
        self.httpd.daemon_threads = True
        self.httpd.lock = threading.Lock()
        self.httpd.log = []
        self.directory = Path(directory)
        self.port = self.httpd.server_address[1]
        self.base = f"http://127.0.0.1:{self.port}/"
        self.thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *exc):
        self.httpd.shutdown()
        self.httpd.server_close()
        self.thread.join(timeout=5)

    def take_log(self) -> list[tuple[str, int]]:
        with self.httpd.lock:
            log, self.httpd.log[:] = list(self.httpd.log), []
        return log


def closed_local_port() -> int:
    """A port of 127.0.0.1 nothing listens on (the dead-end proxy)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# --------------------------------------------------------------------------- static HTML
class _Ids(HTMLParser):
    def __init__(self):
        super().__init__(convert_charrefs=True)
        self.ids: set[str] = set()
        self.next_href: str | None = None

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if a.get("id"):
            self.ids.add(a["id"])
        if tag == "a" and a.get("name"):
            self.ids.add(a["name"])
        if tag == "a" and self.next_href is None and "right-next" in (a.get("class") or "").split():
            self.next_href = a.get("href")


@functools.lru_cache(maxsize=None)
def parse_static(path: Path) -> _Ids:
    p = _Ids()
    p.feed(path.read_text(encoding="utf-8", errors="replace"))
    return p


def is_chapter(html_dir: Path, page: str) -> bool:
    """A chapter page: one built from an executed notebook (``<book>/<id>.ipynb`` beside ``_build/html``)."""
    return (Path(html_dir).parent.parent / (Path(page).stem + ".ipynb")).is_file()


def find_pages(html_dir: Path) -> list[str]:
    pages = []
    for p in sorted(html_dir.rglob("*.html")):
        rel = p.relative_to(html_dir)
        if rel.parts[0] in NOT_PAGES:
            continue
        pages.append(rel.as_posix())
    # index first, then intro, then the rest in name order
    order = {"index.html": 0, "intro.html": 1}
    return sorted(pages, key=lambda r: (order.get(r, 2), r))


def screenshot_page(html_dir: Path, pages: list[str]) -> str | None:
    """The first chapter after the introduction: intro.html's ``next`` link."""
    intro = html_dir / "intro.html"
    if intro.is_file():
        nxt = parse_static(intro).next_href
        if nxt:
            rel = unquote(urlsplit(nxt).path)
            if rel in pages:
                return rel
    rest = [p for p in pages if p not in ("index.html", "intro.html", "genindex.html", "search.html")]
    return rest[0] if rest else (pages[0] if pages else None)


# --------------------------------------------------------------------------- browser
CHROME_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--no-default-browser-check",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--disable-default-apps",
    "--disable-extensions",
    "--disable-domain-reliability",
    "--disable-client-side-phishing-detection",
    "--disable-dev-shm-usage",
    "--no-pings",
    "--mute-audio",
    "--host-resolver-rules=MAP * ~NOTFOUND, EXCLUDE 127.0.0.1, EXCLUDE localhost",
    f"--window-size={WIDTH},{HEIGHT}",
]

WAIT_MATHJAX = r"""
const done = arguments[arguments.length - 1];
const limit = arguments[0];
const t0 = Date.now();
const wants = !!document.querySelector('script[src*="mathjax" i]');
function poll() {
  const MJ = window.MathJax;
  if (MJ && MJ.startup && MJ.startup.promise) {
    MJ.startup.promise.then(
      () => done({state: 'done', version: MJ.version || ''}),
      (e) => done({state: 'error', error: String(e && (e.message || e))}));
    return;
  }
  if (!wants) { done({state: 'none'}); return; }
  if (Date.now() - t0 > limit) { done({state: 'timeout'}); return; }
  setTimeout(poll, 50);
}
poll();
"""

WAIT_IMAGES = r"""
const done = arguments[arguments.length - 1];
const limit = arguments[0];
const imgs = Array.from(document.images);
imgs.forEach((i) => { if (i.loading === 'lazy') i.loading = 'eager'; });
const pending = imgs.filter((i) => !i.complete).map((i) => new Promise((res) => {
  i.addEventListener('load', res, {once: true});
  i.addEventListener('error', res, {once: true});
}));
setTimeout(() => done(false), limit);
Promise.all(pending).then(() => done(true));
"""

COLLECT = r"""
const SKIP = new Set(['SCRIPT', 'STYLE', 'PRE', 'CODE', 'TEXTAREA', 'NOSCRIPT', 'TEMPLATE',
                      'KBD', 'SAMP', 'MJX-CONTAINER', 'SVG']);
const r = {};
r.url = location.href;
r.title = document.title;
r.images = Array.from(document.images).map((i) => ({
  src: i.currentSrc || i.src || i.getAttribute('src') || '', complete: i.complete,
  w: i.naturalWidth, h: i.naturalHeight, alt: i.getAttribute('alt') || ''}));
r.text = (document.querySelector('main') || document.body).innerText;
// the chapter summary box: present, and before any figure, image or section heading of the article
const art = document.querySelector('article') || document.querySelector('main') || document.body;
const box = art.querySelector('.chapter-summary');
const before = (sel) => { const e = art.querySelector(sel);
  return !e || !!(box.compareDocumentPosition(e) & Node.DOCUMENT_POSITION_FOLLOWING); };
r.summary = !box ? 'missing' : (!before('figure, img') ? 'after a figure' : (!before('h2') ? 'after a section' : 'first'));
r.mjx = document.querySelectorAll('mjx-container').length;
r.mathjax_loaded = !!(window.MathJax && window.MathJax.startup);
r.math = Array.from(document.querySelectorAll('span.math, div.math')).filter((e) => !e.closest('pre'));
r.math_total = r.math.length;
r.math_unrendered = r.math.filter((e) => !e.querySelector('mjx-container'))
  .map((e) => e.textContent.trim().slice(0, 100));
delete r.math;
r.merror = Array.from(document.querySelectorAll('mjx-merror')).map((e) =>
  (e.getAttribute('data-mjx-error') || e.textContent || '').slice(0, 100));
// text outside code, grouped by its nearest block, where TeX delimiters remain
const groups = new Map();
const walker = document.createTreeWalker(document.body, NodeFilter.SHOW_TEXT, {
  acceptNode(n) {
    for (let e = n.parentElement; e; e = e.parentElement) {
      if (SKIP.has(e.tagName.toUpperCase()) || (e.classList && e.classList.contains('highlight')))
        return NodeFilter.FILTER_REJECT;
    }
    return NodeFilter.FILTER_ACCEPT;
  }});
const BLOCK = 'p,li,td,th,dd,dt,h1,h2,h3,h4,h5,h6,figcaption,caption,blockquote,div,section,body';
for (let n = walker.nextNode(); n; n = walker.nextNode()) {
  const b = n.parentElement.closest(BLOCK) || document.body;
  groups.set(b, (groups.get(b) || '') + n.nodeValue);
}
r.tex_text = [];
for (const t of groups.values()) if (/\$|\\[(\[]|\\begin\{/.test(t)) r.tex_text.push(t.slice(0, 2000));
r.links = Array.from(document.querySelectorAll('a[href]')).map((a) => [a.getAttribute('href'), a.href]);
const ids = Array.from(document.querySelectorAll('[id]')).map((e) => e.id);
Array.from(document.querySelectorAll('a[name]')).forEach((a) => ids.push(a.getAttribute('name')));
r.ids = ids;
r.next = (document.querySelector('a.right-next') || {}).href || null;
return r;
"""

RAW_TEX = [
    re.compile(r"\$\$.+?\$\$", re.S),
    re.compile(r"\\\(.+?\\\)", re.S),
    re.compile(r"\\\[.+?\\\]", re.S),
    re.compile(r"\\begin\{[A-Za-z*]+\}"),
    re.compile(r"(?<![\\$])\$(?=\S)[^$\n]*?(?:\\[A-Za-z]+|[_^]\{)[^$\n]*?(?<=\S)\$(?!\$)"),
]


def raw_tex(texts: list[str]) -> list[str]:
    found = []
    for t in texts:
        for rx in RAW_TEX:
            for m in rx.finditer(t):
                s = " ".join(m.group(0).split())
                found.append(s if len(s) <= 80 else s[:77] + "...")
    return found


class Browser:
    def __init__(self, args, proxy_port: int):
        self.args = args
        self.proxy_port = proxy_port
        self.driver = None
        self.profile = None

    def start(self):
        os.environ["SE_OFFLINE"] = "true"  # belt and braces: Selenium Manager never runs
        os.environ["SE_AVOID_STATS"] = "true"
        try:
            from selenium import webdriver
            from selenium.webdriver.chrome.service import Service
        except ImportError as e:
            raise CheckError(f"selenium is not installed in this environment ({e}); "
                             "it is pinned in environment.txt") from e
        for exe in (self.args.chromium, self.args.chromedriver):
            if not os.access(exe, os.X_OK):
                raise CheckError(f"{exe} is missing: apt-get install -y chromium chromium-driver "
                                 "(`make check-html` does it)")
        self.profile = tempfile.mkdtemp(prefix="check-html-profile-")
        opts = webdriver.ChromeOptions()
        opts.binary_location = self.args.chromium
        for a in CHROME_ARGS:
            opts.add_argument(a)
        opts.add_argument(f"--user-data-dir={self.profile}")
        # everything that is not loopback goes to a closed local port (covers IP literals,
        # which the host-resolver rules do not see); loopback bypasses proxies by default
        opts.add_argument(f"--proxy-server=http://127.0.0.1:{self.proxy_port}")
        opts.set_capability("goog:loggingPrefs", {"browser": "ALL", "performance": "ALL"})
        opts.add_experimental_option("perfLoggingPrefs", {"enableNetwork": True, "enablePage": False})
        opts.page_load_strategy = "normal"
        self.driver_log = Path(self.profile).with_suffix(".chromedriver.log")
        service = Service(executable_path=self.args.chromedriver, log_output=str(self.driver_log))
        try:
            self.driver = webdriver.Chrome(service=service, options=opts)
        except Exception as e:
            tail = self.driver_log.read_text(errors="replace")[-3000:] if self.driver_log.exists() else ""
            raise CheckError(f"cannot start {self.args.chromium} through {self.args.chromedriver}: "
                             f"{type(e).__name__}: {e}\n{tail}") from e
        d = self.driver
        d.set_page_load_timeout(self.args.timeout)
        d.set_script_timeout(self.args.timeout + 5)
        d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride",
                          {"width": WIDTH, "height": HEIGHT, "deviceScaleFactor": 1, "mobile": False})
        self.version = d.capabilities.get("browserVersion", "?")
        return self

    def quit(self):
        if self.driver is not None:
            try:
                self.driver.quit()
            except Exception:
                pass
            self.driver = None
        if self.profile:
            shutil.rmtree(self.profile, ignore_errors=True)
            try:
                self.driver_log.unlink()
            except OSError:
                pass
            self.profile = None

    def logs(self, kind: str) -> list[dict]:
        return self.driver.get_log(kind)  # a failure here is a browser error, never "no errors"

    def screenshot(self, path: Path, max_height: int) -> tuple[int, int]:
        d = self.driver
        height = int(d.execute_script(
            "return Math.max(document.documentElement.scrollHeight, document.body.scrollHeight)"))
        height = max(HEIGHT, min(height, max_height))
        # a window as tall as the shot (captureBeyondViewport with a clip shifts this
        # theme's layout sideways), then back to the normal window
        metrics = {"width": WIDTH, "deviceScaleFactor": 1, "mobile": False}
        d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {**metrics, "height": height})
        try:
            d.execute_script("window.scrollTo(0, 0)")
            time.sleep(0.5)  # let the relayout settle
            shot = d.execute_cdp_cmd("Page.captureScreenshot", {"format": "png", "fromSurface": True})
        finally:
            d.execute_cdp_cmd("Emulation.setDeviceMetricsOverride", {**metrics, "height": HEIGHT})
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(shot["data"]))
        return WIDTH, height


# --------------------------------------------------------------------------- checks
def is_network_local(url: str) -> bool:
    parts = urlsplit(url)
    scheme = parts.scheme.lower()
    if scheme in INTERNAL_SCHEMES:
        return True
    if scheme in ("http", "https", "ws", "wss"):
        return (parts.hostname or "").lower() in LOCAL_HOSTS
    return False  # file:, ftp:, ... : not from the server either


class Report:
    def __init__(self):
        self.failures: dict[str, list[str]] = defaultdict(list)  # page -> messages
        self.counts = defaultdict(int)
        self.link_pages: set[str] = set()  # pages with a broken link

    def fail(self, page: str, msg: str):
        self.failures[page].append(msg)

    @property
    def n_failures(self) -> int:
        return sum(len(v) for v in self.failures.values())


def network_events(entries: list[dict]):
    """(attempted URLs, failed local loads) from DevTools performance-log entries."""
    urls, by_id, failed = [], {}, []
    for e in entries:
        try:
            msg = json.loads(e["message"])["message"]
        except (KeyError, ValueError, TypeError):
            continue
        method, p = msg.get("method", ""), msg.get("params", {})
        if method == "Network.requestWillBeSent":
            url = p.get("request", {}).get("url", "")
            urls.append(url)
            by_id[p.get("requestId")] = url
        elif method == "Network.webSocketCreated":
            urls.append(p.get("url", ""))
        elif method == "Network.responseReceived":
            resp = p.get("response", {})
            if int(resp.get("status", 0) or 0) >= 400 and is_network_local(resp.get("url", "")):
                failed.append(f"HTTP {resp.get('status')} for {resp.get('url')}")
        elif method == "Network.loadingFailed" and not p.get("canceled"):
            url = by_id.get(p.get("requestId"), "?")
            if is_network_local(url) and not url.startswith(("data:", "blob:")):
                failed.append(f"load failed ({p.get('errorText', '?')}) for {url}")
    return urls, failed


def check_page(br: Browser, server: Server, page: str, rep: Report, args) -> dict | None:
    from selenium.common.exceptions import TimeoutException

    d = br.driver
    url = server.base + page
    # every page as a first visit: no localStorage / sessionStorage left by the last one
    try:
        d.execute_cdp_cmd("Storage.clearDataForOrigin", {
            "origin": server.base.rstrip("/"), "storageTypes": "local_storage,session_storage"})
    except Exception:
        pass
    try:
        d.get(url)
    except TimeoutException:
        rep.fail(page, f"page did not load within {args.timeout:g} s")
        try:
            d.execute_script("window.stop()")
        except Exception:
            pass
    mj = d.execute_async_script(WAIT_MATHJAX, int(args.timeout * 1000))
    if mj["state"] == "timeout":
        rep.fail(page, "MathJax did not start within the timeout")
    elif mj["state"] == "error":
        rep.fail(page, f"MathJax startup failed: {mj.get('error')}")
    if not d.execute_async_script(WAIT_IMAGES, 10_000):
        rep.fail(page, "images still loading after 10 s")
    info = d.execute_script(COLLECT)

    # images
    for img in info["images"]:
        rep.counts["images"] += 1
        if not (img["complete"] and img["w"] > 0 and img["h"] > 0):
            rep.fail(page, f"image not loaded ({img['w']}x{img['h']}, complete={img['complete']}): "
                           f"{img['src']}")
        if re.fullmatch(r"[0-9a-f]{32,}(\.\w+)?", img["alt"].strip()):
            rep.fail(page, f"image alt text is a hash, not a description: {img['alt'][:20]}... ({img['src']})")
    # every chapter (a page executed from a notebook) leads with its summary box
    if is_chapter(server.directory, page) and info.get("summary") != "first":
        rep.fail(page, f"chapter-summary box {info.get('summary')}: every chapter page must begin with it")
    # values a reader cannot use: Python's "nan" where a number belongs
    for m in re.finditer(r"(?<![\w.])nan(?!\w)", info["text"]):
        rep.fail(page, f"'nan' shown: ...{info['text'][max(0, m.start() - 60):m.end() + 20]!r}...")
    # math
    rep.counts["equations"] += info["mjx"]
    if info["math_total"]:
        rep.counts["pages_with_math"] += 1
        if not info["mathjax_loaded"]:
            rep.fail(page, f"{info['math_total']} math elements but MathJax is not loaded")
        elif info["mjx"] == 0:
            rep.fail(page, f"{info['math_total']} math elements but no mjx-container")
    for t in info["math_unrendered"]:
        rep.fail(page, f"math not rendered by MathJax: {t}")
    for t in info["merror"]:
        rep.fail(page, f"MathJax TeX error: {t}")
    for t in raw_tex(info["tex_text"]):
        rep.fail(page, f"raw TeX left in the text: {t}")

    # console
    for e in br.logs("browser"):
        level = e.get("level", "")
        if level == "SEVERE":
            rep.fail(page, f"console error: {e.get('message', '')}")
        elif level == "WARNING":
            rep.counts["console_warnings"] += 1
            if args.verbose:
                print(f"  {page}: console warning: {e.get('message', '')}")

    # network: browser side and server side
    urls, failed = network_events(br.logs("performance"))
    rep.counts["requests"] += len(urls)
    for u in urls:
        if not is_network_local(u):
            rep.fail(page, f"request to a non-local address: {u}")
    for f in failed:
        rep.fail(page, f)
    for path, status in server.take_log():  # what the browser log may not show
        if status >= 400 and not any(f.endswith(server.base.rstrip("/") + path) for f in failed):
            rep.fail(page, f"server answered {status} for {path}")
    return info


def check_links(pages_info: dict[str, dict], html_dir: Path, base: str, rep: Report):
    """Every <a href> into the book: the file exists, the fragment is an id of its DOM."""
    broken: dict[str, set[str]] = defaultdict(set)
    root = html_dir.resolve()
    for page, info in pages_info.items():
        for raw, absolute in info["links"]:
            parts = urlsplit(absolute)
            if parts.scheme.lower() in ("http", "https") and absolute.startswith(base):
                pass
            elif parts.scheme.lower() == "file":
                broken[f"{raw}: a file: URL"].add(page)
                continue
            else:
                rep.counts["external_links"] += parts.scheme.lower() in ("http", "https")
                continue
            rep.counts["links"] += 1
            rel = unquote(parts.path[len(urlsplit(base).path):])
            if rel == "" or rel.endswith("/"):
                rel += "index.html"
            target = (root / rel).resolve()
            if root not in target.parents and target != root:
                broken[f"{raw}: outside the HTML directory"].add(page)
                continue
            if not target.is_file():
                broken[f"{raw}: no file {rel}"].add(page)
                continue
            frag = unquote(parts.fragment)
            if not frag:
                continue
            rep.counts["fragments"] += 1
            if target.suffix != ".html":
                broken[f"{raw}: #fragment on a non-HTML file {rel}"].add(page)
                continue
            rel_key = target.relative_to(root).as_posix()
            ids = set(pages_info[rel_key]["ids"]) if rel_key in pages_info else parse_static(target).ids
            if frag not in ids:
                broken[f"{raw}: no id \"{frag}\" in {rel_key}"].add(page)
    rep.link_pages = set().union(*broken.values()) if broken else set()
    for what, on in sorted(broken.items()):
        on = sorted(on)
        where = ", ".join(on[:5]) + (f" and {len(on) - 5} more" if len(on) > 5 else "")
        rep.fail("links", f"broken internal link {what} (on {where})")


# --------------------------------------------------------------------------- main
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--html-dir", type=Path, default=DEFAULT_HTML,
                    help="the built HTML (default: book/_build/html)")
    ap.add_argument("--screenshot", type=Path, default=None,
                    help="where to save the chapter screenshot (default: <html-dir>/../screenshot.png)")
    ap.add_argument("--screenshot-page", default=None,
                    help="page to screenshot (default: the chapter after intro.html)")
    ap.add_argument("--screenshot-max-height", type=int, default=3000)
    ap.add_argument("--timeout", type=float, default=30.0, help="page-load timeout, s (default 30)")
    ap.add_argument("--chromium", default=CHROMIUM)
    ap.add_argument("--chromedriver", default=CHROMEDRIVER)
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    sys.stdout.reconfigure(line_buffering=True)  # keep stdout and stderr in order in CI logs

    t0 = time.monotonic()
    html_dir = args.html_dir.resolve()
    if not (html_dir / "index.html").is_file():
        print(f"check-html: {html_dir}/index.html does not exist: run `make book` first", file=sys.stderr)
        return 2
    pages = find_pages(html_dir)
    shot_page = args.screenshot_page or screenshot_page(html_dir, pages)
    shot_path = args.screenshot or html_dir.parent / "screenshot.png"

    # make SIGTERM (make, CI) run the clean-up below
    def _terminated(signum, frame):
        raise KeyboardInterrupt
    signal.signal(signal.SIGTERM, _terminated)

    rep = Report()
    infos: dict[str, dict] = {}
    shot = None
    br = Browser(args, closed_local_port())
    base = ""
    try:
        with Server(html_dir) as server:
            base = server.base
            br.start()
            print(f"check-html: {len(pages)} pages of {html_dir} at {server.base} "
                  f"in headless Chromium {br.version}")
            restarts = 0
            for page in pages:
                tp = time.monotonic()
                try:
                    info = check_page(br, server, page, rep, args)
                except Exception as e:  # the browser or its tab died: note it, go on with a new one
                    from selenium.common.exceptions import WebDriverException
                    if not isinstance(e, WebDriverException):
                        raise
                    rep.fail(page, f"browser error: {type(e).__name__}: {str(e).splitlines()[0]}")
                    restarts += 1
                    if restarts > 3:
                        rep.fail("browser", "too many browser restarts, stopping")
                        break
                    br.quit()
                    br.start()
                    continue
                infos[page] = info
                rep.counts["pages"] += 1
                if page == shot_page:
                    try:
                        shot = br.screenshot(shot_path, args.screenshot_max_height)
                    except Exception as e:
                        rep.fail(page, f"screenshot failed: {type(e).__name__}: {e}")
                if args.verbose:
                    print(f"  {page}: {len(info['images'])} images, {info['mjx']} equations, "
                          f"{len(info['links'])} links, {time.monotonic() - tp:.1f} s")
            check_links(infos, html_dir, server.base, rep)
    except CheckError as e:
        print(f"check-html: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("check-html: interrupted", file=sys.stderr)
        return 130
    finally:
        br.quit()

    if shot_page and shot is None and not any("screenshot" in m for m in rep.failures.get(shot_page, [])):
        rep.fail("screenshot", f"no screenshot taken (page {shot_page} not checked)")
    c = rep.counts
    print(f"check-html: {c['pages']}/{len(pages)} pages checked, {c['images']} images, "
          f"{c['equations']} equations on {c['pages_with_math']} pages with math, "
          f"{c['links']} internal links ({c['fragments']} with #fragment; "
          f"{c['external_links']} external links not followed), {c['requests']} requests, "
          f"{c['console_warnings']} console warnings, in {time.monotonic() - t0:.1f} s")
    if shot:
        print(f"check-html: screenshot of {shot_page} ({shot[0]}x{shot[1]}) -> {shot_path}")
    bad_pages = {p for p in pages if p in rep.failures or p in rep.link_pages or p not in infos}
    n_failed = len(bad_pages) or (1 if rep.n_failures else 0)
    if rep.n_failures:
        # the same problem on many pages (a theme script, say) is listed once
        grouped: dict[str, list[str]] = defaultdict(list)
        for page in sorted(rep.failures):
            for msg in rep.failures[page]:
                msg = msg.replace(base + page, "<page>").replace(base, "/")
                msg = re.sub(r"^(console error: <page>) \d+:\d+ ", r"\1 ", msg)
                if page not in grouped[msg]:
                    grouped[msg].append(page)
        print(f"check-html: FAILED, {rep.n_failures} problems ({len(grouped)} distinct):", file=sys.stderr)
        for msg, on in sorted(grouped.items(), key=lambda kv: (kv[1][0], kv[0])):
            if len(on) == 1:
                print(f"  {on[0]}: {msg}", file=sys.stderr)
            else:
                print(f"  {len(on)} pages ({', '.join(on[:4])}{', ...' if len(on) > 4 else ''}): {msg}",
                      file=sys.stderr)
        sys.stderr.flush()
        print(f"check-html: {len(pages) - len(bad_pages)} passed, {n_failed} failed", flush=True)
        return 1
    print(f"check-html: {len(pages)} passed, 0 failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
