#!/usr/bin/python3
"""The web app in a real browser: headless Chromium driven by Selenium against a daemon of
this build (Debian's chromium, chromium-driver and python3-selenium). Submits a run with the
form, sees it in the table, watches its live plot gain points and its live frame refresh,
sorts and filters the table through the API, sees a field error carry the API's detail,
cancels a run, plays a recorded trajectory, and asks for the token of a daemon started with
--token (then follows a run's SSE stream and fetches a download with it). Fails on any
JavaScript console error. Screenshots go to the artefact folder.

usage: browser_test.py GRANULARD_BINARY ARTEFACT_DIR
"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from web_common import start_daemon, call, browser, check, failures, finish, SMALL_DRUM  # noqa: E402
from selenium.webdriver.common.by import By
from selenium.webdriver.support.ui import Select, WebDriverWait
from selenium.webdriver.support import expected_conditions as EC

BINARY, ARTEFACTS = sys.argv[1], sys.argv[2]
os.makedirs(ARTEFACTS, exist_ok=True)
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
    daemon, url = start_daemon(BINARY, [])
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
                  "f_duration_sim_time": "2000", "f_sampling_interval": "0.05", "f_integrator_safety": "0.5"}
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
        # The picture of the grains is the daemon's live frame, refreshed while the run runs.
        wait.until(lambda drv: int(drv.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-refreshes") or 0) >= 1)
        r1 = int(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-refreshes"))
        t1 = float(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-t"))
        time.sleep(1.5)
        r2 = int(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-refreshes"))
        t2 = float(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-t"))
        check(r2 > r1 and t2 > t1, "the live frame refreshes during the run: t = %g then %g" % (t1, t2))
        check("live frame" in d.find_element(By.ID, "frame-note").text, "the picture says it is the live frame")
        shot(d, "run_live")
        console_errors(d, "run page")

        # The run is in the table.
        d.get(url + "/#/runs")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % run_id)))
        check(True, "the run is listed in the runs table")
        shot(d, "runs")

        # Sorting by a column header asks the API for that order.
        d.find_element(By.CSS_SELECTOR, 'button.sort[data-sort="status"]').click()
        wait.until(lambda drv: "sort=status" in drv.current_url)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'button.sort[data-sort="status"][aria-pressed="true"]')))
        shown = [tr.get_attribute("data-run") for tr in d.find_elements(By.CSS_SELECTOR, "tbody tr[data-run]")]
        api_order = [r["id"] for r in call(url, "/runs?sort=status")[1]["runs"]]
        check(shown == api_order and len(shown) >= 1, "sort by status: the table's order is GET /runs?sort=status's")
        d.find_element(By.CSS_SELECTOR, 'button.sort[data-sort="status"]').click()
        wait.until(lambda drv: "sort=-status" in drv.current_url)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'th[aria-sort="descending"] button[data-sort="status"]')))
        # The friction filter (an equality filter on a choice parameter) goes to the API.
        Select(d.find_element(By.ID, "flt-grains.friction")).select_by_value("haff_werner")
        d.find_element(By.CSS_SELECTOR, 'form[aria-label=filters] button[type=submit]').click()
        wait.until(lambda drv: "grains.friction=haff_werner" in drv.current_url)
        wait.until(lambda drv: "No runs match." in drv.find_element(By.TAG_NAME, "main").text)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, '#flt-grains\\.friction option[value="haff_werner"][selected]')))
        check(call(url, "/runs?grains.friction=haff_werner")[1]["runs"] == [], "friction filter: no composite run has Haff-Werner friction, as the API says")
        Select(d.find_element(By.ID, "flt-grains.friction")).select_by_value("none")
        d.find_element(By.CSS_SELECTOR, 'form[aria-label=filters] button[type=submit]').click()
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % run_id)))
        check("grains.friction=none" in d.current_url, "friction filter none lists the run")
        console_errors(d, "runs sorted and filtered")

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
        code, other = call(url, "/runs", dict(SMALL_DRUM, seed=2, duration={"sim_time": 5}, output={"trajectory_interval": 0.5}))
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

        # The trajectory of the other run plays in its page.
        deadline = time.time() + 60
        while time.time() < deadline and call(url, "/runs/" + other["id"])[1]["status"] not in ("succeeded", "failed"):
            time.sleep(0.3)
        frames = call(url, "/runs/%s/trajectory" % other["id"])[1]["frames"]
        d.get(url + "/#/run/" + other["id"])
        wait.until(EC.presence_of_element_located((By.ID, "traj-slider")))
        check(d.find_element(By.ID, "traj-slider").get_attribute("max") == str(frames - 1) and frames > 2,
              "the player has the run's %d frames" % frames)
        d.find_element(By.ID, "traj-play").click()
        wait.until(lambda drv: int(drv.find_element(By.CSS_SELECTOR, 'canvas[aria-label^="trajectory"]').get_attribute("data-frame") or 0) >= 2)
        check(True, "the player plays the frames")
        d.find_element(By.ID, "traj-play").click()
        shot(d, "run_trajectory")
        console_errors(d, "trajectory player")
    finally:
        d.quit()
        daemon.terminate()
        daemon.wait(20)

    # A daemon with a token: the page asks once and then works.
    daemon, url = start_daemon(BINARY, ["--token", "s3cret-token"])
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
        # The live stream and downloads carry the token as a header too (fetch, not EventSource).
        code, run = call(url, "/runs", dict(SMALL_DRUM, duration={"sim_time": 3}), token="s3cret-token")
        d.get(url + "/#/run/" + run["id"])
        wait.until(lambda drv: plot_points(drv, "theta") > 0)
        check(True, "with --token the run page's SSE stream delivers samples")
        got = d.execute_async_script(
            "const done = arguments[0]; rawFetch('/runs/%s/frame.json').then((r) => done(r.status));" % run["id"])
        check(got == 200, "a download through the page's fetch carries the token (frame.json: %s)" % got)
        check(call(url, "/runs/%s/frame.json" % run["id"])[0] == 401, "the same download without the token is refused")
        # The first API calls meet the 401 that opens the dialog.
        console_errors(d, "token", expected=[("/runs", 401), ("/scenarios", 401), ("/health", 401)])
    finally:
        d.quit()
        daemon.terminate()
        daemon.wait(20)

    finish("browser test", t0)


main()
