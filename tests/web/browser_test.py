#!/usr/bin/python3
"""The web app in a real browser: headless Chromium driven by Selenium against a daemon of
this build (Debian's chromium, chromium-driver and python3-selenium), in a laptop-sized window
(1366x768) where no page may scroll sideways. Submits a run with the form (Enter submits,
after the dry run's estimate with its trajectory frames), sees it in the table, watches its
live plot gain points and its live frame refresh, sorts, filters (choice, two numeric ranges)
and pages the table through the API, reaches every control with Tab (focus visible) and opens
a run with Enter, ticks two runs and compares them, sees a field error carry the API's detail,
follows a heap's avalanches and a silo's discharge live, cancels a run, plays a recorded
trajectory, and asks once for the token of a daemon started with --token (then follows a
run's SSE stream and saves downloads with it, the token in no URL). Fails on any JavaScript
console error. Screenshots go to the artefact folder.

usage: browser_test.py GRANULARD_BINARY ARTEFACT_DIR
"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from web_common import WORK, start_daemon, call, browser, check, failures, finish, SMALL_DRUM  # noqa: E402
from selenium.webdriver.common.by import By
from selenium.webdriver.common.keys import Keys
from selenium.webdriver.common.action_chains import ActionChains
from selenium.webdriver.support.ui import Select, WebDriverWait
from selenium.webdriver.support import expected_conditions as EC

BINARY, ARTEFACTS = sys.argv[1], sys.argv[2]
os.makedirs(ARTEFACTS, exist_ok=True)
# A heap small enough for seconds that still has avalanches (34 of them at 60 grains, 209 at
# 300), and a narrow silo that discharges from its first seconds on.
HEAP = {"scenario": "heap", "seed": 3, "preset": "quick", "grains": {"model": "sphere", "count": 150},
        "heap": {"platform_length": 12}, "integrator": {"safety": 0.5}}
SILO = {"scenario": "silo", "preset": "quick", "grains": {"count": 80}, "silo": {"width": 70, "orifice": 24, "transient": 1},
        "duration": {"sim_time": 40}, "sampling": {"interval": 0.1}}


def console_errors(d, page, expected=()):
    """Fails on every console error but the answers a page asks for on purpose: `expected` holds
    (url part, status) pairs, e.g. the 422 of a dry run with a bad value."""
    for e in d.get_log("browser"):
        if any(part in e["message"] and "status of %d" % status in e["message"] for part, status in expected):
            continue
        if e["level"] == "SEVERE":
            failures.append("console error on %s: %s" % (page, e["message"][:300]))
            print("FAIL console error on %s: %s" % (page, e["message"][:300]), flush=True)


def fits(d, page):
    """A laptop screen: the page never scrolls sideways."""
    w = d.execute_script("return [document.documentElement.scrollWidth, document.documentElement.clientWidth]")
    check(w[0] <= w[1], "%s fits 1366 px: %d px wide in a %d px window" % (page, w[0], w[1]))


def shot(d, name):
    d.save_screenshot(os.path.join(ARTEFACTS, name + ".png"))


def plot_points(d, name):
    els = d.find_elements(By.CSS_SELECTOR, '.plot[aria-label="plot of %s"]' % name)
    return int(els[0].get_attribute("data-points") or 0) if els else 0


def shown_runs(d):
    return [tr.get_attribute("data-run") for tr in d.find_elements(By.CSS_SELECTOR, "tbody tr[data-run]")]


def wait_status(url, run_id, done=("succeeded", "failed", "cancelled"), timeout=90):
    deadline = time.time() + timeout
    while time.time() < deadline:
        status = call(url, "/runs/" + run_id)[1]["status"]
        if status in done:
            return status
        time.sleep(0.3)
    return "timeout"


def apply_filters(d, wait, want_in_url):
    d.find_element(By.CSS_SELECTOR, 'form[aria-label=filters] button[type=submit]').click()
    wait.until(lambda drv: all(w in drv.current_url for w in want_in_url))
    wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, "table[aria-label=runs], main p.muted")))
    time.sleep(0.3)


def keyboard(d, page):
    """Tab from the top reaches every visible control, each with a visible focus ring."""
    controls = d.execute_script("""
      const vis = (e) => e.getClientRects().length > 0 && getComputedStyle(e).visibility !== 'hidden';
      const all = [...document.querySelectorAll('a[href], button:not([disabled]), input:not([disabled]), select:not([disabled])')].filter(vis);
      all.forEach((e, k) => { e.dataset.kbIndex = k; delete e.dataset.kbReached; });
      document.activeElement.blur();
      window.scrollTo(0, 0);
      return all.length;""")
    unringed = []
    d.execute_script("document.querySelector('a.brand').focus(); document.querySelector('a.brand').dataset.kbReached = '1';")
    for _ in range(controls + 10):
        ActionChains(d).send_keys(Keys.TAB).perform()
        ring = d.execute_script("""
          const e = document.activeElement;
          if (!e || e === document.body) return null;
          e.dataset.kbReached = '1';
          const s = getComputedStyle(e);
          return [e.tagName + (e.id ? '#' + e.id : '') + ' ' + (e.textContent || '').trim().slice(0, 20),
                  s.outlineStyle !== 'none' && parseFloat(s.outlineWidth) >= 1];""")
        if ring and not ring[1]:
            unringed.append(ring[0])
    missed = d.execute_script("""return [...document.querySelectorAll('[data-kb-index]:not([data-kb-reached])')]
                                   .map((e) => e.tagName + ' ' + (e.id || e.textContent.trim().slice(0, 30)));""")
    check(controls > 5 and not missed, "%s: Tab reaches all %d controls (missed: %s)" % (page, controls, missed[:5]))
    check(not unringed, "%s: every focused control shows its focus (without: %s)" % (page, unringed[:5]))


def main():
    t0 = time.time()
    daemon, url = start_daemon(BINARY, ["--workers", "2"])
    d = browser()
    wait = WebDriverWait(d, 30)
    try:
        d.get(url + "/")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, "table[aria-label=runs], main p.muted")))
        check("Runs" in d.find_element(By.TAG_NAME, "h1").text, "/ shows the runs table")
        console_errors(d, "runs (empty)")

        # Submit with the form: the estimate (with the trajectory's frames) first, then Enter.
        d.get(url + "/#/submit?scenario=drum&preset=quick")
        wait.until(EC.presence_of_element_located((By.ID, "f_grains_count")))
        fields = {"f_grains_count": "8", "f_drum_diameter": "36", "f_drum_settle_max_time": "0.5",
                  "f_duration_sim_time": "2000", "f_sampling_interval": "0.05", "f_integrator_safety": "0.5",
                  "f_output_trajectory_interval": "100"}
        for fid, v in fields.items():
            e = d.find_element(By.ID, fid)
            e.clear()
            e.send_keys(v)
        body = dict(SMALL_DRUM, duration={"sim_time": 2000}, output={"trajectory_interval": 100})
        est = call(url, "/runs?dry_run=true", body)[1]["estimate"]
        want = "trajectory: %d frames" % est["trajectory"]["frames"]
        wait.until(lambda drv: want in drv.find_element(By.ID, "estimate").text)
        text = d.find_element(By.ID, "estimate").text
        check("steps" in text and "wall time" in text and want in text,
              "the dry run's estimate (steps, wall time, %s) is shown before submitting: %r" % (want, text))
        fits(d, "submit form")
        shot(d, "submit")
        d.find_element(By.ID, "f_output_trajectory_interval").send_keys(Keys.ENTER)
        wait.until(lambda drv: drv.current_url.split("#")[-1].startswith("/run/"))
        run_id = d.current_url.split("/run/")[1]
        check(run_id.startswith("r"), "Enter in the form submitted run " + run_id)

        # The live plot gains points between two reads while the run goes on.
        wait.until(lambda drv: plot_points(drv, "theta") > 0)
        first = plot_points(d, "theta")
        time.sleep(2.0)
        second = plot_points(d, "theta")
        status = call(url, "/runs/" + run_id)[1]["status"]
        check(second > first, "the live plot grows: %d then %d points (run %s)" % (first, second, status))
        check(plot_points(d, "v_bar") > 0, "v_bar(t) is plotted live too")
        # The picture of the grains is the daemon's live frame, refreshed while the run runs.
        wait.until(lambda drv: int(drv.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-refreshes") or 0) >= 1)
        r1 = int(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-refreshes"))
        t1 = float(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-t"))
        time.sleep(1.5)
        r2 = int(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-refreshes"))
        t2 = float(d.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-t"))
        check(r2 > r1 and t2 > t1, "the live frame refreshes during the run: t = %g then %g" % (t1, t2))
        check("live frame" in d.find_element(By.ID, "frame-note").text, "the picture says it is the live frame")
        # Progress, time left, the resolved parameters, the events log and the downloads.
        # (one script reads both: the progress panel is redrawn as progress events arrive)
        progress = lambda: d.execute_script(  # noqa: E731
            "return [document.getElementById('eta').textContent,"
            " Number(document.querySelector('[aria-label=\"run progress\"]').getAttribute('aria-valuenow'))]")
        wait.until(lambda drv: progress()[0].endswith(("s", "min", "h", "d")) and progress()[1] > 0)
        check(True, "the run page shows progress and time left (%s, %s %%)" % tuple(progress()))
        main_text = d.find_element(By.TAG_NAME, "main").text
        check("grains.count" in main_text and "integrator.safety" in main_text, "the parameters as resolved are listed")
        check(len(d.find_elements(By.CSS_SELECTOR, 'table[aria-label=events] tbody tr')) > 0, "the events log has rows")
        links = {a.get_attribute("download") for a in d.find_elements(By.CSS_SELECTOR, "a[download]")}
        obs = [o["name"] for o in call(url, "/runs/%s/observables" % run_id)[1]["observables"]]
        want = {"%s_%s.csv" % (run_id, o) for o in obs} | {run_id + ".svg", run_id + ".xyz"}
        check(want <= links, "downloads: a CSV of each observable (%s) and the snapshot" % ", ".join(obs))
        fits(d, "run page")
        shot(d, "run_live")
        console_errors(d, "run page")

        # The run is in the table.
        d.get(url + "/#/runs")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % run_id)))
        check(True, "the run is listed in the runs table")
        fits(d, "runs table")
        shot(d, "runs")

        # Sorting by a column header asks the API for that order.
        d.find_element(By.CSS_SELECTOR, 'button.sort[data-sort="status"]').click()
        wait.until(lambda drv: "sort=status" in drv.current_url)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'button.sort[data-sort="status"][aria-pressed="true"]')))
        api_order = [r["id"] for r in call(url, "/runs?sort=status")[1]["runs"]]
        shown = shown_runs(d)
        check(shown == api_order and len(shown) >= 1, "sort by status: the table's order is GET /runs?sort=status's")
        d.find_element(By.CSS_SELECTOR, 'button.sort[data-sort="status"]').click()
        wait.until(lambda drv: "sort=-status" in drv.current_url)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'th[aria-sort="descending"] button[data-sort="status"]')))
        # The friction filter (an equality filter on a choice parameter) goes to the API.
        Select(d.find_element(By.ID, "flt-grains.friction")).select_by_value("haff_werner")
        apply_filters(d, wait, ["grains.friction=haff_werner"])
        wait.until(lambda drv: "No runs match." in drv.find_element(By.TAG_NAME, "main").text)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, '#flt-grains\\.friction option[value="haff_werner"][selected]')))
        check(call(url, "/runs?grains.friction=haff_werner")[1]["runs"] == [], "friction filter: no composite run has Haff-Werner friction, as the API says")
        Select(d.find_element(By.ID, "flt-grains.friction")).select_by_value("none")
        apply_filters(d, wait, ["grains.friction=none"])
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % run_id)))
        check(True, "friction filter none lists the run")
        console_errors(d, "runs sorted and filtered")

        # Runs of other scenes and seeds, for ranges, pages, comparison and their own pages.
        other = call(url, "/runs", dict(SMALL_DRUM, seed=2, duration={"sim_time": 5}, output={"trajectory_interval": 0.5}))[1]["id"]
        check(wait_status(url, other) == "succeeded", "a second drum (seed 2, with a trajectory) succeeded")
        heap = call(url, "/runs", HEAP)[1]["id"]

        # Two numeric ranges at once (min. and max.), from the page to the API.
        d.get(url + "/#/runs")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % heap)))
        Select(d.find_element(By.ID, "flt-range-0")).select_by_value("grains.count")
        d.find_element(By.ID, "flt-min-0").send_keys("8")
        d.find_element(By.ID, "flt-max-0").send_keys("8")
        d.find_element(By.ID, "flt-add-range").click()
        Select(d.find_element(By.ID, "flt-range-1")).select_by_value("duration.sim_time")
        d.find_element(By.ID, "flt-max-1").send_keys("100")
        apply_filters(d, wait, ["min.grains.count=8", "max.grains.count=8", "max.duration.sim_time=100"])
        api_ids = [r["id"] for r in call(url, "/runs?min.grains.count=8&max.grains.count=8&max.duration.sim_time=100")[1]["runs"]]
        check(shown_runs(d) == api_ids == [other], "ranges grains.count in [8, 8] and duration.sim_time <= 100: the seed-2 drum alone, as the API lists")
        check(d.find_element(By.ID, "flt-min-0").get_attribute("value") == "8" and
              Select(d.find_element(By.ID, "flt-range-1")).first_selected_option.get_attribute("value") == "duration.sim_time",
              "the ranges stay in the form after applying")

        # Paging through the API's pages, one run a page.
        d.get(url + "/#/runs?page_size=1")
        pages = [call(url, "/runs?page_size=1")[1]]
        pages.append(call(url, "/runs?page_size=1&page_token=" + pages[0]["next_page_token"])[1])
        wait.until(lambda drv: shown_runs(drv) == [pages[0]["runs"][0]["id"]])
        d.find_element(By.XPATH, "//button[starts-with(text(), 'Next page')]").click()
        wait.until(lambda drv: shown_runs(drv) == [pages[1]["runs"][0]["id"]])
        d.find_element(By.XPATH, "//button[starts-with(text(), 'Next page')]").click()
        wait.until(lambda drv: len(shown_runs(drv)) == 1 and shown_runs(drv)[0] not in (pages[0]["runs"][0]["id"], pages[1]["runs"][0]["id"]))
        d.find_element(By.XPATH, "//button[contains(text(), 'Previous page')]").click()
        wait.until(lambda drv: shown_runs(drv) == [pages[1]["runs"][0]["id"]])
        d.find_element(By.XPATH, "//button[contains(text(), 'Previous page')]").click()
        wait.until(lambda drv: shown_runs(drv) == [pages[0]["runs"][0]["id"]])
        check(True, "Next and Previous page walk the API's pages (page_size=1) forth and back")

        # The keyboard: every control by Tab, then a run opened with Enter on its row's link.
        d.get(url + "/#/runs")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % other)))
        keyboard(d, "runs table")
        d.execute_script("document.querySelector('tr[data-run=\"%s\"] a').focus()" % other)
        ActionChains(d).send_keys(Keys.ENTER).perform()
        wait.until(lambda drv: drv.current_url.endswith("/run/" + other))
        check(True, "Enter on a row's link opens its run page")

        # Tick two runs in the table, compare them: the overlay and their differing parameters.
        d.get(url + "/#/runs")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % other)))
        for rid in (run_id, other):
            d.find_element(By.CSS_SELECTOR, 'tr[data-run="%s"] input[type=checkbox]' % rid).click()
        d.find_element(By.XPATH, "//button[text()='Compare selected (2)']").click()
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'table[aria-label="differing parameters"]')))
        check(set(d.current_url.split("ids=")[1].split("&")[0].split(",")) == {run_id, other}, "Compare opens with the two ticked runs")
        rows = {tr.find_elements(By.TAG_NAME, "td")[0].text for tr in d.find_elements(By.CSS_SELECTOR, 'table[aria-label="differing parameters"] tbody tr')}
        check({"seed", "duration.sim_time"} <= rows, "compare lists the differing seed and duration (%s)" % sorted(rows)[:6])
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, '[aria-label="overlay of theta"] canvas')))
        check(True, "compare overlays theta of both runs")
        time.sleep(1)
        fits(d, "compare")
        shot(d, "compare")
        console_errors(d, "compare")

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
        keyboard(d, "submit form")
        console_errors(d, "submit with a bad value", expected=[("/runs?dry_run=true", 422)])

        # A heap followed live: its avalanches arrive over the stream as points.
        d.get(url + "/#/run/" + heap)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, '.plot[aria-label="plot of avalanche.size_grains"]')))
        live_at_open = call(url, "/runs/" + heap)[1]["status"]
        check(wait_status(url, heap) == "succeeded", "the heap succeeded")
        n_av = len(call(url, "/runs/%s/events?types=avalanche&limit=1000" % heap)[1]["events"])
        wait.until(lambda drv: plot_points(drv, "avalanche.size_grains") >= n_av)
        check(n_av > 0 and plot_points(d, "avalanche.size_grains") == n_av,
              "heap (%s when opened): the avalanche plot has the run's %d avalanches" % (live_at_open, n_av))
        check(plot_points(d, "heap_mass") > 0, "heap: m_h(t) is plotted")
        d.get(url + "/#/run/" + other)
        wait.until(lambda drv: plot_points(drv, "theta") > 0)
        check(not d.find_elements(By.CSS_SELECTOR, '.plot[aria-label^="plot of rotation_started"]'),
              "drum: its one rotation_started event gets no plot of its own")
        console_errors(d, "heap page")

        # A silo: its page learns the observables from the API; discharge and flow rate grow live.
        silo = call(url, "/runs", SILO)[1]["id"]
        d.get(url + "/#/run/" + silo)
        silo_obs = [o["name"] for o in call(url, "/runs/%s/observables" % silo)[1]["observables"]]
        wait.until(lambda drv: plot_points(drv, "flow_rate") > 0)
        a = [plot_points(d, n) for n in ("discharged_mass", "flow_rate")]
        time.sleep(2.0)
        b = [plot_points(d, n) for n in ("discharged_mass", "flow_rate")]
        check(b[0] > a[0] and b[1] > a[1], "silo: discharged_mass and flow_rate grow live: %s then %s points" % (a, b))
        check({"discharged_mass", "flow_rate"} <= set(silo_obs) and
              all(d.find_elements(By.CSS_SELECTOR, '.plot[aria-label="plot of %s"]' % n) for n in silo_obs),
              "silo: a plot for each observable the API lists (%s)" % ", ".join(silo_obs))
        call(url, "/runs/%s/cancel" % silo, {})
        console_errors(d, "silo page")

        # Cancel a running run from its page, by the keyboard: the focused button keeps its
        # focus while progress events redraw the panel around it, then Enter presses it.
        d.get(url + "/#/run/" + run_id)
        wait.until(EC.element_to_be_clickable((By.XPATH, "//button[text()='Cancel run']")))
        d.execute_script("[...document.querySelectorAll('button')].find((b) => b.textContent === 'Cancel run').focus()")
        time.sleep(2.0)
        check(d.execute_script("return document.activeElement.textContent") == "Cancel run",
              "the focused Cancel button keeps the focus through 2 s of progress redraws")
        ActionChains(d).send_keys(Keys.ENTER).perform()
        check(wait_status(url, run_id, ("cancelled",), 30) == "cancelled", "cancel from the run page (Enter) cancels the run")
        wait.until(lambda drv: "cancelled" in drv.find_element(By.TAG_NAME, "main").text)
        console_errors(d, "cancel")

        # The trajectory of the other run plays in its page.
        frames = call(url, "/runs/%s/trajectory" % other)[1]["frames"]
        d.get(url + "/#/run/" + other)
        wait.until(EC.presence_of_element_located((By.ID, "traj-slider")))
        check(d.find_element(By.ID, "traj-slider").get_attribute("max") == str(frames - 1) and frames > 2,
              "the player has the run's %d frames" % frames)
        d.find_element(By.ID, "traj-play").click()
        wait.until(lambda drv: int(drv.find_element(By.CSS_SELECTOR, 'canvas[aria-label^="trajectory"]').get_attribute("data-frame") or 0) >= 2)
        check(True, "the player plays the frames")
        d.find_element(By.ID, "traj-play").click()
        keyboard(d, "run page")
        shot(d, "run_trajectory")
        console_errors(d, "trajectory player")
    finally:
        d.quit()
        daemon.terminate()
        daemon.wait(20)

    # A daemon with a token: the page asks once and then works, the token in headers only.
    daemon, url = start_daemon(BINARY, ["--token", "s3cret-token"])
    downloads = os.path.join(WORK, "downloads")
    os.makedirs(downloads)
    d = browser(downloads)
    wait = WebDriverWait(d, 30)
    try:
        d.get(url + "/")
        dialog_input = wait.until(EC.visibility_of_element_located((By.ID, "token-input")))
        shot(d, "token_dialog")
        dialog_input.send_keys("s3cret-token" + Keys.ENTER)
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, "table[aria-label=runs], main p.muted")))
        check("Runs" in d.find_element(By.TAG_NAME, "h1").text, "with --token the page asks for the token, then shows the runs")
        # The live stream and downloads carry the token as a header too (fetch, not EventSource).
        code, run = call(url, "/runs", dict(SMALL_DRUM, duration={"sim_time": 3}, output={"trajectory_interval": 1}), token="s3cret-token")
        d.get(url + "/#/run/" + run["id"])
        wait.until(lambda drv: plot_points(drv, "theta") > 0)
        check(True, "with --token the run page's SSE stream delivers samples")
        deadline = time.time() + 60
        while time.time() < deadline and call(url, "/runs/" + run["id"], token="s3cret-token")[1]["status"] != "succeeded":
            time.sleep(0.3)
        wait.until(EC.presence_of_element_located((By.ID, "traj-slider")))
        for name in ("%s_theta.csv" % run["id"], run["id"] + "_trajectory.xyz"):
            d.find_element(By.CSS_SELECTOR, 'a[download="%s"]' % name).click()
        path = lambda n: os.path.join(downloads, n)  # noqa: E731
        deadline = time.time() + 20
        while time.time() < deadline and not (os.path.exists(path("%s_theta.csv" % run["id"])) and
                                              os.path.exists(path(run["id"] + "_trajectory.xyz"))):
            time.sleep(0.2)
        csv = open(path("%s_theta.csv" % run["id"])).read() if os.path.exists(path("%s_theta.csv" % run["id"])) else ""
        xyz = open(path(run["id"] + "_trajectory.xyz")).read() if os.path.exists(path(run["id"] + "_trajectory.xyz")) else ""
        check(csv.count("\n") > 10 and csv.split("\n")[1][0].isdigit(), "with --token the CSV download saves the series (%d lines)" % csv.count("\n"))
        check("Properties=species" in xyz, "with --token the trajectory download saves the extended XYZ (%d bytes)" % len(xyz))
        check(call(url, "/runs/%s/observables/theta?format=csv" % run["id"])[0] == 401, "the same download without the token is refused")
        # Asked once: other pages do not ask again; no address the page fetched holds the token.
        for h in ("#/submit", "#/runs", "#/run/" + run["id"]):
            d.get(url + "/" + h)
            time.sleep(1)
            check(not d.execute_script("return document.getElementById('token-dialog').open"), "no second token dialog on " + h)
        used = d.execute_script("return performance.getEntriesByType('resource').map((e) => e.name).concat([location.href])")
        check(len(used) > 3 and not any("s3cret" in u for u in used), "the token is in none of the %d addresses the page used" % len(used))
        # The first API calls meet the 401 that opens the dialog.
        console_errors(d, "token", expected=[("/runs", 401), ("/scenarios", 401), ("/health", 401)])
    finally:
        d.quit()
        daemon.terminate()
        daemon.wait(20)

    finish("browser test", t0)


main()
