#!/usr/bin/python3
"""The web app in a real browser: headless Chromium driven by Selenium against a daemon of
this build (Debian's chromium, chromium-driver and python3-selenium). Submits a run with the
form, sees it in the table, watches its live plot gain points, sees a field error carry the
API's detail, cancels a run, and asks for the token of a daemon started with --token.
Fails on any JavaScript console error. Screenshots go to the artefact folder.

usage: browser_test.py GRANULARD_BINARY ARTEFACT_DIR
"""
import json
import os
import subprocess
import sys
import tempfile
import time
import urllib.request

from selenium import webdriver
from selenium.webdriver.chrome.service import Service
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import WebDriverWait
from selenium.webdriver.support import expected_conditions as EC

BINARY, ARTEFACTS = sys.argv[1], sys.argv[2]
os.makedirs(ARTEFACTS, exist_ok=True)
WORK = tempfile.mkdtemp(prefix="granulard-web-")
failures = []

# A small drum that runs for several seconds: long enough to watch, short enough for CI.
SMALL_DRUM = {"scenario": "drum", "preset": "quick", "grains": {"count": 8}, "drum": {"diameter": 36, "settle_max_time": 0.5},
              "duration": {"sim_time": 200}, "sampling": {"interval": 0.05}, "integrator": {"safety": 0.5}}


def start_daemon(extra):
    db = os.path.join(WORK, "web%d.db" % len(os.listdir(WORK)))
    proc = subprocess.Popen([BINARY, "serve", "--host", "127.0.0.1", "--port", "0", "--db", db] + extra,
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
            return r.status, json.loads(r.read() or b"null")
    except urllib.error.HTTPError as e:
        return e.code, json.loads(e.read() or b"null")


def browser():
    o = webdriver.ChromeOptions()
    for a in ("--headless=new --no-sandbox --disable-gpu --disable-quic --no-first-run --disable-background-networking "
              "--disable-component-update --disable-sync --disable-dev-shm-usage --window-size=1366,900").split():
        o.add_argument(a)
    o.add_argument("--user-data-dir=" + tempfile.mkdtemp(prefix="chrome-", dir=WORK))
    o.binary_location = "/usr/bin/chromium"
    o.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    return webdriver.Chrome(service=Service("/usr/bin/chromedriver"), options=o)


def check(cond, what):
    print(("ok   " if cond else "FAIL ") + what, flush=True)
    if not cond:
        failures.append(what)


def console_errors(d, page, expected=()):
    """Fails on every console error but the answers a page asks for on purpose: `expected` holds
    (url part, status) pairs, e.g. the 422 of a dry run with a bad value."""
    for e in d.get_log("browser"):
        if any(part in e["message"] and "status of %d" % status in e["message"] for part, status in expected):
            continue
        if e["level"] == "SEVERE":
            failures.append("console error on %s: %s" % (page, e["message"][:300]))
            print("FAIL console error on %s: %s" % (page, e["message"][:300]), flush=True)


def shot(d, name):
    d.save_screenshot(os.path.join(ARTEFACTS, name + ".png"))


def plot_points(d, name):
    els = d.find_elements(By.CSS_SELECTOR, '.plot[aria-label="plot of %s"]' % name)
    return int(els[0].get_attribute("data-points") or 0) if els else 0


def main():
    t0 = time.time()
    daemon, url = start_daemon([])
    d = browser()
    wait = WebDriverWait(d, 30)
    try:
        d.get(url + "/")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, "table[aria-label=runs], main p.muted")))
        check("Runs" in d.find_element(By.TAG_NAME, "h1").text, "/ shows the runs table")
        console_errors(d, "runs (empty)")

        # Submit with the form.
        d.get(url + "/#/submit?scenario=drum&preset=quick")
        wait.until(EC.presence_of_element_located((By.ID, "f_grains_count")))
        fields = {"f_grains_count": "8", "f_drum_diameter": "36", "f_drum_settle_max_time": "0.5",
                  "f_duration_sim_time": "200", "f_sampling_interval": "0.05", "f_integrator_safety": "0.5"}
        for fid, v in fields.items():
            e = d.find_element(By.ID, fid)
            e.clear()
            e.send_keys(v)
        wait.until(lambda drv: "steps" in drv.find_element(By.ID, "estimate").text)
        check("wall time" in d.find_element(By.ID, "estimate").text, "the dry run's estimate is shown before submitting")
        shot(d, "submit")
        d.find_element(By.CSS_SELECTOR, "form button[type=submit]").click()
        wait.until(lambda drv: drv.current_url.split("#")[-1].startswith("/run/"))
        run_id = d.current_url.split("/run/")[1]
        check(run_id.startswith("r"), "the form made run " + run_id)

        # The live plot gains points between two reads while the run goes on.
        wait.until(lambda drv: plot_points(drv, "theta") > 0)
        first = plot_points(d, "theta")
        time.sleep(2.0)
        second = plot_points(d, "theta")
        status = call(url, "/runs/" + run_id)[1]["status"]
        check(second > first, "the live plot grows: %d then %d points (run %s)" % (first, second, status))
        shot(d, "run_live")
        console_errors(d, "run page")

        # The run is in the table.
        d.get(url + "/#/runs")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % run_id)))
        check(True, "the run is listed in the runs table")
        shot(d, "runs")

        # A field error carries the API's detail for that pointer.
        bad = dict(SMALL_DRUM)
        bad["drum"] = dict(SMALL_DRUM["drum"], omega=-1)
        code, problem = call(url, "/runs?dry_run=true", bad)
        expected = next(e["detail"] for e in problem["errors"] if e["pointer"] == "/drum/omega")
        d.get(url + "/#/submit?scenario=drum&preset=quick")
        wait.until(EC.presence_of_element_located((By.ID, "f_drum_omega")))
        d.find_element(By.ID, "f_drum_omega").send_keys("-1")
        wait.until(lambda drv: drv.find_element(By.ID, "f_drum_omega-err").text != "")
        shown = d.find_element(By.ID, "f_drum_omega-err").text
        check(code == 422 and shown == expected, "field error at /drum/omega: %r (API: %r)" % (shown, expected))
        check(d.find_element(By.ID, "f_drum_omega").get_attribute("aria-invalid") == "true", "the field is marked invalid")
        shot(d, "submit_field_error")
        time.sleep(1)  # the debounced dry run of the last keystroke
        console_errors(d, "submit with a bad value", expected=[("/runs?dry_run=true", 422)])

        # Compare two runs.
        code, other = call(url, "/runs", dict(SMALL_DRUM, seed=2, duration={"sim_time": 5}))
        d.get(url + "/#/compare?ids=%s,%s" % (run_id, other["id"]))
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'table[aria-label="differing parameters"]')))
        check("seed" in d.find_element(By.CSS_SELECTOR, 'table[aria-label="differing parameters"]').text, "compare lists the differing seed")
        time.sleep(1)
        shot(d, "compare")
        console_errors(d, "compare")

        # Cancel a running run from its page.
        d.get(url + "/#/run/" + run_id)
        button = wait.until(EC.element_to_be_clickable((By.XPATH, "//button[text()='Cancel run']")))
        button.click()
        deadline = time.time() + 30
        while time.time() < deadline and call(url, "/runs/" + run_id)[1]["status"] != "cancelled":
            time.sleep(0.3)
        check(call(url, "/runs/" + run_id)[1]["status"] == "cancelled", "cancel from the run page cancels the run")
        wait.until(lambda drv: "cancelled" in drv.find_element(By.TAG_NAME, "main").text)
        console_errors(d, "cancel")
    finally:
        d.quit()
        daemon.terminate()
        daemon.wait(20)

    # A daemon with a token: the page asks once and then works.
    daemon, url = start_daemon(["--token", "s3cret-token"])
    d = browser()
    wait = WebDriverWait(d, 30)
    try:
        d.get(url + "/")
        dialog_input = wait.until(EC.visibility_of_element_located((By.ID, "token-input")))
        shot(d, "token_dialog")
        dialog_input.send_keys("s3cret-token")
        d.find_element(By.CSS_SELECTOR, "#token-form button").click()
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, "table[aria-label=runs], main p.muted")))
        check("Runs" in d.find_element(By.TAG_NAME, "h1").text, "with --token the page asks for the token, then shows the runs")
        check("s3cret" not in d.current_url, "the token is not in the URL")
        # The first API calls meet the 401 that opens the dialog.
        console_errors(d, "token", expected=[("/runs", 401), ("/scenarios", 401), ("/health", 401)])
    finally:
        d.quit()
        daemon.terminate()
        daemon.wait(20)

    print("browser test: %.1f s" % (time.time() - t0))
    if failures:
        print("FAILED:\n  " + "\n  ".join(failures))
        sys.exit(1)
    print("all browser checks passed")


main()
