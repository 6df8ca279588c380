"""Opens a run's report.html in headless Chromium (over the DevTools protocol) and checks
it as a user's browser would show it: the page loads with no console error, no uncaught
exception and no request outside its folder; every image loads; the episode table sorts
by a number column both ways and by the scene column. Saves a screenshot of the first
screen. Prints one JSON line with what it saw; exit 0 when every check passes, 1 (with
what failed) otherwise.

usage: python3 tests/html_check.py CHROMIUM REPORT.html SCREENSHOT.png [EPISODE.png]
(EPISODE.png: a second screenshot, of the first episode's section)
"""
import base64
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.parse
import urllib.request

import websocket  # websocket-client


class Page:
    def __init__(self, ws_url):
        self.ws = websocket.create_connection(ws_url, timeout=60)
        self.next_id = 0
        self.events = []

    def call(self, method, **params):
        self.next_id += 1
        me = self.next_id
        self.ws.send(json.dumps({"id": me, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == me:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_for(self, method, timeout_s=60):
        deadline = time.time() + timeout_s
        while time.time() < deadline:
            for e in self.events:
                if e.get("method") == method:
                    return e
            self.events.append(json.loads(self.ws.recv()))
        raise RuntimeError(f"no {method} within {timeout_s} s")

    def eval(self, expression):
        r = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in r:
            raise RuntimeError(f"{expression[:60]}...: {r['exceptionDetails']}")
        return r["result"].get("value")


def main(chromium, report, screenshot, episode_shot=None):
    report = os.path.realpath(report)
    folder = os.path.dirname(report)
    profile = tempfile.mkdtemp(prefix="isolate-chromium-")
    # The browser's log goes to a file (a pipe nobody reads could fill and stall it).
    log_path = os.path.join(profile, "chromium.log")
    log = open(log_path, "wb")
    browser = subprocess.Popen(
        [
            chromium,
            "--headless=new",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-dev-shm-usage",
            "--no-first-run",
            "--hide-scrollbars",
            "--remote-debugging-port=0",
            f"--user-data-dir={profile}",
            "--window-size=1280,900",
            "about:blank",
        ],
        stdout=subprocess.DEVNULL,
        stderr=log,
    )
    try:
        port = None
        deadline = time.time() + 60
        while port is None and time.time() < deadline and browser.poll() is None:
            with open(log_path, "rb") as f:
                m = re.search(rb"DevTools listening on ws://127\.0\.0\.1:(\d+)/", f.read())
            if m:
                port = int(m.group(1))
            else:
                time.sleep(0.1)
        if port is None:
            with open(log_path, "rb") as f:
                tail = f.read()[-2000:].decode(errors="replace")
            print(f"Chromium did not start its DevTools endpoint within 60 s:\n{tail}")
            return 1
        targets = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=30))
        target = next(t for t in targets if t["type"] == "page")
        page = Page(target["webSocketDebuggerUrl"])
        for domain in ("Page", "Runtime", "Network", "Log"):
            page.call(f"{domain}.enable")
        url = "file://" + urllib.parse.quote(report)
        page.call("Page.navigate", url=url)
        page.wait_for("Page.loadEventFired")
        problems = []
        # Every request the page made, and what went wrong while loading.
        inside = "file://" + urllib.parse.quote(folder) + "/"
        requests = [e["params"]["request"]["url"] for e in page.events if e.get("method") == "Network.requestWillBeSent"]
        for r in requests:
            if not (r == url or r.startswith(inside) or r.startswith("data:")):
                problems.append(f"request outside the folder: {r}")
        for e in page.events:
            m, p = e.get("method"), e.get("params", {})
            if m == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                problems.append(f"console {p['type']}: {p.get('args')}")
            elif m == "Runtime.exceptionThrown":
                problems.append(f"uncaught exception: {p['exceptionDetails']}")
            elif m == "Log.entryAdded" and p["entry"]["level"] == "error":
                problems.append(f"log error: {p['entry'].get('text')} {p['entry'].get('url', '')}")
            elif m == "Network.loadingFailed":
                problems.append(f"loading failed: {p.get('errorText')}")
        images = page.eval(
            "Array.from(document.images).map(i => [i.getAttribute('src'), i.complete && i.naturalWidth > 0])"
        )
        broken = [src for src, ok in images if not ok]
        if broken:
            problems.append(f"{len(broken)} images did not load, first {broken[:3]}")
        if not images:
            problems.append("the page shows no image")
        # Sorting: by pushes (a number) up and down, then by scene (text).
        column = page.eval(
            "Array.from(document.querySelectorAll('#episodes th')).findIndex(th => th.textContent.trim() === 'pushes')"
        )
        values = (
            "Array.from(document.querySelectorAll('#episodes tbody tr')).map(r => r.cells[%d].dataset.sort)"
        )
        click = "document.querySelectorAll('#episodes th')[%d].click()"
        if column is None or column < 0:
            problems.append("the episode table has no 'pushes' column")
        else:
            before = page.eval(values % column)
            page.eval(click % column)
            up = [float(v) for v in page.eval(values % column)]
            page.eval(click % column)
            down = [float(v) for v in page.eval(values % column)]
            if up != sorted(up) or down != sorted(up, reverse=True) or len(up) != len(before):
                problems.append(f"sorting by pushes gave {up} then {down}")
            page.eval(click % 0)
            scenes = page.eval(values % 0)
            if scenes != sorted(scenes, key=lambda s: s.lower()) and scenes != sorted(scenes):
                problems.append(f"sorting by scene gave {scenes}")
        def capture(path):
            shot = page.call("Page.captureScreenshot", format="png")
            with open(path, "wb") as f:
                f.write(base64.b64decode(shot["data"]))

        if episode_shot:
            if not page.eval("!!document.querySelector('section')"):
                problems.append("the page has no episode section")
            else:
                page.eval("document.querySelector('section').scrollIntoView()")
                capture(episode_shot)
        page.eval("window.scrollTo(0, 0)")
        capture(screenshot)
        if problems:
            print("\n".join(problems))
            return 1
        print(json.dumps({"requests": len(requests), "images": len(images), "rows": len(up)}))
        return 0
    finally:
        browser.kill()
        browser.wait()
        log.close()
        shutil.rmtree(profile, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main(*sys.argv[1:5]))
