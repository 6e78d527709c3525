"""The explorer app: its widgets without a browser, and the Voilà app driven by headless Chromium.

The browser test starts Voilà on a free local port, opens the app in the distribution's Chromium
(Selenium with the system ``chromedriver``), reads the displayed range, changes the drive cycle and
checks that the displayed range follows.  With ``EVTMS_SCREENSHOT=1`` it saves ``figures/explorer.png``
(the README's picture); otherwise it writes nothing into the repository.
"""
import importlib.util
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from evtms import ParameterError, Scenario
from evtms.app.explorer import build_explorer, vehicle_choices

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "notebooks" / "explorer.ipynb"
MODEL3 = ("Tesla Model 3 SR", "model3-sr")
LEAF = ("Nissan Leaf", "2016 Nissan Leaf 30 kWh thrml.yaml")
#: Seconds to wait for the served app (the kernel may compile the model first on a fresh machine).
APP_TIMEOUT_SECONDS = 900


def _range_miles(app) -> float:
    m = re.search(r"range ([0-9.]+) mi", app.range_label.value)
    assert m, app.range_label.value
    return float(m.group(1))


@pytest.fixture(scope="module")
def app():
    return build_explorer(vehicles=[MODEL3, LEAF]).explorer


def test_vehicle_choices_are_the_cars_with_a_thermal_set():
    choices = dict((v, label) for label, v in vehicle_choices())
    assert "model3-sr" in choices and len(choices) >= 4
    assert not any("2022 Tesla Model 3 RWD" in v for v in choices)  # no set of its own


def test_starts_on_the_winter_preset_with_its_range(app):
    s = app.last_summary
    assert app.error_label.value == ""
    assert s["scenario"]["temp_amb_celsius"] == -5.0
    assert _range_miles(app) == pytest.approx(s["range_miles"], abs=0.051)
    assert s["range_miles"] < s["range_no_tms_miles"]
    assert "summer" in app.range_label.value and "winter" in app.range_label.value
    assert app.figure.value[:8] == b"\x89PNG\r\n\x1a\n"
    assert app.timings["total"] >= app.timings["model"] > 0.0


def test_colder_ambient_reruns_the_model_and_lowers_the_range(app):
    before = _range_miles(app)
    app.controls["temp_amb_celsius"].value = -20.0
    assert app.last_summary["scenario"]["temp_amb_celsius"] == -20.0
    assert _range_miles(app) < before
    app.controls["temp_amb_celsius"].value = -5.0
    assert _range_miles(app) == pytest.approx(before, abs=0.051)


def test_whr_parameters_shown_only_for_their_strategy_and_compared_with_s0(app):
    c = app.controls
    assert app._s1_box.layout.display == "none" and app._s2_box.layout.display == "none"
    c["whr"].value = "S2"
    assert app._s2_box.layout.display is None and app._s1_box.layout.display == "none"
    assert app.last_summary["scenario"]["q_whr_watts"] == c["q_whr_watts"].value
    assert "against S0 at these conditions" in app.range_label.value
    c["whr"].value = "S1"
    assert app._s1_box.layout.display is None and app._s2_box.layout.display == "none"
    c["whr"].value = "S0"
    assert "against S0" not in app.range_label.value


def test_bad_combinations_show_the_models_one_line_error(app):
    c = app.controls
    c["whr"].value = "S1"
    c["temp_whr_on_celsius"].value = -4.0  # below T_amb + 3 K at -5 °C
    with pytest.raises(ParameterError) as expected:
        Scenario(**app.scenario_fields())
    assert str(expected.value) in app.error_label.value.replace("&#x27;", "'")
    assert "Traceback" not in app.error_label.value and "\n" not in app.error_label.value
    assert app.last_summary is None and "—" in app.range_label.value
    c["temp_whr_on_celsius"].value = 40.0
    assert app.error_label.value == "" and app.last_summary is not None
    c["vehicle"].value = LEAF[1]  # no heat pump, hence nothing to recover
    assert "no motor waste heat to recover" in app.error_label.value
    c["whr"].value = "S0"
    assert app.error_label.value == "" and app.last_summary["scenario"]["vehicle"] == LEAF[1]
    c["vehicle"].value = MODEL3[1]


def test_updates_draw_into_the_same_figure_the_numbers_of_a_direct_simulate(app):
    """A control change updates the one figure's artists (never a new figure) with what evtms.simulate returns."""
    import numpy as np
    from evtms import simulate

    figure, lines = app.plot.figure, dict(app.plot.lines)
    c = app.controls
    for name, value in (("occupants", 3), ("solar_diffuse_watts_per_square_meter", 350.0), ("whr", "S2"),
                        ("q_whr_watts", 250.0), ("temp_amb_celsius", -12.0)):
        c[name].value = value
        assert app.plot.figure is figure and app.plot.lines == lines
        assert app.error_label.value == ""
        direct = simulate(Scenario(**app.scenario_fields()))
        s0 = simulate(Scenario(**{**app.scenario_fields(), "whr": "S0", "q_whr_watts": None}))
        assert app.last_summary["range_miles"] == direct.summary["range_miles"]
        assert _range_miles(app) == pytest.approx(direct.summary["range_miles"], abs=0.051)
        for node in ("cabin", "battery", "motor"):
            np.testing.assert_array_equal(lines[node].get_ydata(), direct.columns[f"temp_{node}_celsius"])
        np.testing.assert_array_equal(lines["ambient"].get_ydata(), direct.columns["temp_amb_celsius"])
        shown = app.plot.names
        assert shown[:2] == (["this run", "S0 here"] if c["whr"].value != "S0" else ["this run", "summer"])
        ranges = [bar.get_height() for bar in app.plot.range_bars[:len(shown)]]
        assert ranges[0] == direct.summary["range_miles"]
        if "S0 here" in shown:
            assert ranges[1] == s0.summary["range_miles"]
        power = sum(bars[0].get_height() for bars in app.plot.power_bars.values())
        assert power == pytest.approx(sum(direct.summary["pwr_tms_avg_watts"].get(k, 0.0)
                                          for k in app.plot.power_bars), rel=1e-12)
        assert app.plot.no_tms_line.get_ydata()[0] == direct.summary["range_no_tms_miles"]
        top = app.plot.range_bars[0].axes.get_ylim()[1]
        assert max(ranges) <= top  # the kept limits still hold every bar
        assert app.figure.value[:8] == b"\x89PNG\r\n\x1a\n"
    c["whr"].value, c["occupants"].value = "S0", 1
    c["solar_diffuse_watts_per_square_meter"].value, c["temp_amb_celsius"].value = 200.0, -5.0


def test_the_png_is_the_canvas_pixels():
    import io

    import numpy as np
    from PIL import Image

    from evtms.app.explorer import png_bytes

    rgba = np.random.default_rng(0).integers(0, 256, size=(7, 5, 4), dtype=np.uint8)
    with Image.open(io.BytesIO(png_bytes(rgba))) as image:
        assert image.size == (5, 7) and image.mode == "RGB"
        np.testing.assert_array_equal(np.asarray(image), rgba[:, :, :3])


# --- the served app in a real browser ---------------------------------------------------------------------------

def _missing_browser() -> str | None:
    missing = [name for name in ("chromium", "chromedriver") if shutil.which(name) is None]
    missing += [m for m in ("selenium", "voila") if importlib.util.find_spec(m) is None]
    return ", ".join(missing) or None


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def voila_url(tmp_path):
    """Voilà serving the explorer notebook on a free local port; stopped (with its kernel) afterwards."""
    missing = _missing_browser()
    if missing:
        pytest.skip(f"no headless browser for the explorer test: {missing} not found "
                    "(apt-get install chromium chromium-driver; selenium and voila from requirements.lock)")
    port = _free_port()
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
           "JUPYTER_RUNTIME_DIR": str(tmp_path / "runtime")}
    log = open(tmp_path / "voila.log", "wb")
    proc = subprocess.Popen([sys.executable, "-m", "voila", str(NOTEBOOK), f"--port={port}", "--no-browser",
                             "--Voila.ip=127.0.0.1", "--VoilaExecutor.startup_timeout=300"],
                            cwd=ROOT, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    url = f"http://127.0.0.1:{port}/"
    try:
        deadline = time.monotonic() + 120
        while True:
            assert proc.poll() is None, (tmp_path / "voila.log").read_text()[-2000:]
            try:
                urllib.request.urlopen(url + "voila/static/voila.js", timeout=5).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    pytest.fail("Voilà did not serve within 120 s: " + (tmp_path / "voila.log").read_text()[-2000:])
                time.sleep(0.5)
        yield url
    finally:
        try:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=20)
        except ProcessLookupError:
            pass
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        log.close()
        try:  # the kernel Voilà started is in the same process group
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.mark.slow
def test_served_app_reruns_when_a_control_moves(voila_url):
    from selenium import webdriver
    from selenium.common.exceptions import StaleElementReferenceException
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.by import By
    from selenium.webdriver.support.ui import Select, WebDriverWait

    options = webdriver.ChromeOptions()
    options.binary_location = shutil.which("chromium")
    for arg in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
                "--window-size=1320,1000", "--hide-scrollbars"):
        options.add_argument(arg)
    driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")), options=options)
    try:
        driver.set_page_load_timeout(APP_TIMEOUT_SECONDS)
        driver.get(voila_url)
        # the app re-renders its outputs: an element found a moment ago may be replaced, so the waits retry
        stale = (StaleElementReferenceException,)
        wait = WebDriverWait(driver, APP_TIMEOUT_SECONDS, poll_frequency=0.5, ignored_exceptions=stale)
        value = wait.until(lambda d: d.find_elements(By.CSS_SELECTOR, ".evtms-range-value")
                           and d.find_element(By.CSS_SELECTOR, ".evtms-range-value").text)
        first = re.search(r"range ([0-9.]+) mi", value)
        assert first, value
        moved = time.perf_counter()
        WebDriverWait(driver, 60, poll_frequency=0.2, ignored_exceptions=stale).until(
            lambda d: Select(d.find_element(By.CSS_SELECTOR, ".evtms-cycle select")).select_by_visible_text("HWFET")
            or True)
        changed = WebDriverWait(driver, 300, poll_frequency=0.2, ignored_exceptions=stale).until(
            lambda d: (t := d.find_element(By.CSS_SELECTOR, ".evtms-range-value").text) != value and t)
        print(f"explorer: displayed range changed {time.perf_counter() - moved:.2f} s after the control moved")
        second = re.search(r"range ([0-9.]+) mi", changed)
        assert second, changed
        assert float(second.group(1)) != float(first.group(1))
        error = WebDriverWait(driver, 60, poll_frequency=0.2, ignored_exceptions=stale).until(
            lambda d: [d.find_element(By.CSS_SELECTOR, ".evtms-error").text])
        assert error == [""]
        if os.environ.get("EVTMS_SCREENSHOT") == "1":
            WebDriverWait(driver, 60).until(lambda d: "figure" in d.find_element(By.CSS_SELECTOR, ".evtms-timing").text)
            time.sleep(2.0)  # the new figure
            driver.save_screenshot(str(ROOT / "figures" / "explorer.png"))
    finally:
        driver.quit()
