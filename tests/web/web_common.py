"""What the web tests and the docs' screenshot script share: the daemon, API calls, checks,
Chromium (Selenium is imported only by browser(), so the readers test does without it)."""
import json
import os
import subprocess
import sys
import tempfile
import time
import urllib.request

WORK = tempfile.mkdtemp(prefix="granulard-web-")
failures = []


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
    db = os.path.join(WORK, "web%d.db" % len(os.listdir(WORK)))
    proc = subprocess.Popen([binary, "serve", "--host", "127.0.0.1", "--port", "0", "--db", db] + extra,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if "listening on " not in line:
        raise RuntimeError("daemon did not start: " + line + proc.stderr.read())
    url = line.split("listening on ")[1].split()[0]
    return proc, url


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


def browser():
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    o = webdriver.ChromeOptions()
    for a in ("--headless=new --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
              "--disable-component-update --disable-sync --disable-dev-shm-usage --window-size=1366,900").split():
        o.add_argument(a)
    o.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="chrome-", dir=WORK))
    o.binary_location = "/usr/bin/chromium"
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)


