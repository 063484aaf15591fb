#!/usr/bin/python3
"""Renders the screenshots of docs/web/ (not a test: run it by hand after changing the page).
A daemon of this build with two workers gets a few small drums, two heaps and a silo, then headless
Chromium saves the runs table, a run page while its drum turns, a heap's page with its
avalanches, the trajectory player, the compare view and the submit form with a field error.

usage: doc_screenshots.py GRANULARD_BINARY OUT_DIR
"""
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from web_common import start_daemon, call, browser, SMALL_DRUM  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.support.ui import WebDriverWait  # noqa: E402
from selenium.webdriver.support import expected_conditions as EC  # noqa: E402

BINARY, OUT = sys.argv[1], sys.argv[2]


def wait_status(url, ids, timeout=120):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if all(call(url, "/runs/" + i)[1]["status"] in ("succeeded", "failed", "cancelled") for i in ids):
            return
        time.sleep(0.5)


def main():
    daemon, url = start_daemon(BINARY, ["--workers", "2"])
    d = browser()
    wait = WebDriverWait(d, 60)
    try:
        short = dict(SMALL_DRUM, duration={"sim_time": 4}, output={"trajectory_interval": 0.25})
        drums = [call(url, "/runs", dict(short, seed=s, drum=dict(SMALL_DRUM["drum"], omega=w)))[1]["id"]
                 for s, w in ((1, 0.02), (2, 0.05), (3, 0.1))]
        heap = call(url, "/runs", {"scenario": "heap", "seed": 3, "preset": "quick", "grains": {"model": "sphere", "count": 10},
                                   "heap": {"platform_length": 30}, "integrator": {"safety": 0.5}})[1]["id"]
        silo = call(url, "/runs", {"scenario": "silo", "preset": "quick", "grains": {"count": 80},
                                   "silo": {"width": 70, "orifice": 24, "transient": 1}, "duration": {"sim_time": 10},
                                   "sampling": {"interval": 0.1}})[1]["id"]
        avalanches = call(url, "/runs", {"scenario": "heap", "seed": 4, "preset": "quick", "grains": {"model": "sphere", "count": 100},
                                         "heap": {"platform_length": 12}, "integrator": {"safety": 0.5}})[1]["id"]
        wait_status(url, drums + [heap, silo, avalanches])
        call(url, "/runs", dict(SMALL_DRUM, seed=5, drum=dict(SMALL_DRUM["drum"], omega=-1)))  # refused: not listed
        live = call(url, "/runs", dict(SMALL_DRUM, seed=9, output={"trajectory_interval": 1}))[1]["id"]

        d.get(url + "/#/run/" + live)
        wait.until(lambda drv: int(drv.find_element(By.CSS_SELECTOR, ".plot[aria-label='plot of theta']").get_attribute("data-points") or 0) > 300)
        wait.until(lambda drv: int(drv.find_element(By.CSS_SELECTOR, "canvas.frame").get_attribute("data-refreshes") or 0) > 3)
        time.sleep(0.5)
        d.save_screenshot(os.path.join(OUT, "run_live.png"))

        d.get(url + "/#/runs?sort=status")
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'tr[data-run="%s"]' % live)))
        for run_id in drums[:2]:
            d.find_element(By.CSS_SELECTOR, 'tr[data-run="%s"] input[type=checkbox]' % run_id).click()
        time.sleep(0.3)
        d.save_screenshot(os.path.join(OUT, "runs.png"))

        # Taller, so that the list of differing parameters is in the picture with the overlay.
        d.set_window_size(1366, 1150)
        d.get(url + "/#/compare?ids=" + ",".join(drums))
        wait.until(EC.presence_of_element_located((By.CSS_SELECTOR, 'table[aria-label="differing parameters"]')))
        time.sleep(1)
        d.save_screenshot(os.path.join(OUT, "compare.png"))
        d.set_window_size(1366, 768)

        d.get(url + "/#/run/" + drums[1])
        wait.until(EC.presence_of_element_located((By.ID, "traj-slider")))
        d.execute_script("document.getElementById('trajectory').scrollIntoView()")
        d.find_element(By.ID, "traj-play").click()
        time.sleep(1.5)
        d.find_element(By.ID, "traj-play").click()
        time.sleep(0.3)
        d.save_screenshot(os.path.join(OUT, "run_trajectory.png"))

        d.get(url + "/#/run/" + avalanches)
        wait.until(lambda drv: int(drv.find_element(By.CSS_SELECTOR, ".plot[aria-label='plot of avalanche.size_grains']").get_attribute("data-points") or 0) > 0)
        d.execute_script("window.scrollTo(0, document.querySelector('.plots').getBoundingClientRect().top + window.scrollY - 10)")
        time.sleep(0.5)
        d.save_screenshot(os.path.join(OUT, "run_heap.png"))

        d.get(url + "/#/submit?scenario=drum&preset=quick")
        wait.until(EC.presence_of_element_located((By.ID, "f_drum_omega")))
        d.find_element(By.ID, "f_drum_omega").send_keys("-1")
        wait.until(lambda drv: drv.find_element(By.ID, "f_drum_omega-err").text != "")
        d.execute_script("document.getElementById('f_drum_omega').scrollIntoView({block: 'center'})")
        time.sleep(0.3)
        d.save_screenshot(os.path.join(OUT, "submit_field_error.png"))
        call(url, "/runs/%s/cancel" % live, {})
    finally:
        d.quit()
        daemon.terminate()
        daemon.wait(20)


main()
