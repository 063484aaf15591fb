"""What the web tests and the docs' screenshot script share: the daemon, API calls, checks,
Chromium (Selenium is imported only by browser(), so the readers test does without it)."""
import atexit
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

# Databases, daemon logs and Chromium's profiles, removed when the script ends, also on a
# failure or ctest's timeout (SIGTERM becomes an exit, so atexit runs); KEEP_WORK=1 keeps it.
WORK = tempfile.mkdtemp(prefix="granulard-web-")
failures = []
_daemons = []


def _cleanup():
    for proc in _daemons:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if os.environ.get("KEEP_WORK") == "1":
        print("kept " + WORK)
    else:
        shutil.rmtree(WORK, ignore_errors=True)


atexit.register(_cleanup)
signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def finish(name, t0):
    """Prints the wall time and every failure; exits 1 if there was one."""
    print("%s: %.1f s" % (name, time.time() - t0))
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print("all %s checks passed" % name.split()[0])

# A small drum that runs for several seconds: long enough to watch, short enough for CI.
SMALL_DRUM = {"scenario": "drum", "preset": "quick", "grains": {"count": 8}, "drum": {"diameter": 36, "settle_max_time": 0.5},
              "duration": {"sim_time": 200}, "sampling": {"interval": 0.05}, "integrator": {"safety": 0.5}}


def start_daemon(binary, extra):
    """Starts `granulard serve` on a free port and a fresh database; its output goes to a file
    (a pipe nobody reads would stop it once full)."""
    n = len(_daemons)
    db, log = os.path.join(WORK, "web%d.db" % n), os.path.join(WORK, "daemon%d.log" % n)
    with open(log, "w") as out:
        proc = subprocess.Popen([binary, "serve", "--host", "127.0.0.1", "--port", "0", "--db", db] + extra,
                                stdout=out, stderr=subprocess.STDOUT, text=True)
    _daemons.append(proc)
    deadline = time.time() + 30
    while time.time() < deadline and proc.poll() is None:
        with open(log) as f:
            text = f.read()
        if "listening on " in text:
            return proc, text.split("listening on ")[1].split()[0]
        time.sleep(0.05)
    with open(log) as f:
        raise RuntimeError("daemon did not start: " + f.read())


def call(url, path, body=None, token=None, method=None):
    req = urllib.request.Request(url + path, data=None if body is None else json.dumps(body).encode(),
                                 method=method or ("POST" if body is not None else "GET"))
    if body is not None:
        req.add_header("Content-Type", "application/json")
    if token:
        req.add_header("Authorization", "Bearer " + token)
    try:
        with urllib.request.urlopen(req, timeout=30) as r:
            raw = r.read()
            return r.status, json.loads(raw or b"null") if "json" in r.headers.get("Content-Type", "json") else raw
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"null")


def browser(downloads=None):
    """Headless Chromium the size of a laptop's screen (1366x768; the page gets what the window
    leaves it). Files the page saves go to `downloads`."""
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    o = webdriver.ChromeOptions()
    for a in ("--headless=new --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
              "--disable-component-update --disable-sync --disable-dev-shm-usage --window-size=1366,768").split():
        o.add_argument(a)
    o.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="chrome-", dir=WORK))
    o.binary_location = "/usr/bin/chromium"
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    d = webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)
    if downloads:
        d.execute_cdp_cmd("Page.setDownloadBehavior", {"behavior": "allow", "downloadPath": downloads})
    return d


