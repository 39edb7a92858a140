"""report.html in a real browser (headless Chromium, Debian's ``chromium``): the page of an
experiment file and of an evolution run each render, on a laptop's width and a phone's,
to a screenshot that is not blank, with every image loaded and nothing on the console."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image
from test_evolve import small_cfg

from physfield.evolve import evolve

# Loads a page in a frame and writes how many of its images loaded: the page itself
# carries no test code.
CHECK = """<!DOCTYPE html><html><body><iframe id="f" src="{page}"></iframe><script>
document.getElementById("f").addEventListener("load", () => {{
  const images = [...document.getElementById("f").contentDocument.images];
  const loaded = images.filter((i) => i.complete && i.naturalWidth > 0).length;
  document.body.insertAdjacentHTML("beforeend", "<p id=result>" + loaded + "/" + images.length);
}});
</script></body></html>"""


def chromium(*args: str) -> subprocess.CompletedProcess[str]:
    browser = shutil.which("chromium")
    if browser is None:
        pytest.fail("headless Chromium is missing: apt-get install chromium (make test does)")
    common = ["--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars"]
    return subprocess.run(
        [browser, *common, "--enable-logging=stderr", "--v=0", *args],
        capture_output=True,
        text=True,
        timeout=120,
    )


def check_in_browser(page: Path, tmp: Path) -> None:
    for width in (1280, 390):  # a laptop, a phone
        shot = tmp / f"{page.stem}-{width}.png"
        result = chromium(f"--window-size={width},2400", f"--screenshot={shot}", page.as_uri())
        assert shot.exists(), result.stderr
        pixels = np.asarray(Image.open(shot).convert("RGB"), dtype=np.float64)
        assert pixels.std() > 20 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200, shot
        console = [line for line in result.stderr.splitlines() if ":CONSOLE" in line]
        assert console == [], console
    check = tmp / f"check-{page.stem}.html"
    check.write_text(CHECK.format(page=page.as_uri()))
    dom = chromium(
        "--allow-file-access-from-files",
        "--virtual-time-budget=10000",
        "--dump-dom",
        check.as_uri(),
    ).stdout
    found = re.search(r"<p id=\"?result\"?>(\d+)/(\d+)", dom)
    assert found is not None, dom[-500:]
    loaded, images = int(found[1]), int(found[2])
    assert images >= 1 and loaded == images, (loaded, images)


def test_an_experiment_files_report_renders_in_a_browser(tmp_path: Path) -> None:
    file = tmp_path / "sweep.toml"
    file.write_text(
        'base = "paper-30s"\nseeds = 2\nduration = 4.0\n'
        'controllers = ["lawnmower", "stico"]\nagainst = "lawnmower"\n'
        '[sweep]\n"agents.count" = [3, 5]\n'
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "physfield.cli", "experiment", "run", str(file), "--out", str(out)]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    page = (out / "report.html").read_text()
    assert "agents.count=5" in page and "[sweep]" in page and "physfield experiment run" in page
    check_in_browser(out / "report.html", tmp_path)


def test_a_runs_report_renders_in_a_browser(tmp_path: Path) -> None:
    run = tmp_path / "run"
    evolve(small_cfg(**{"evolution.generations": 2}), run)
    cmd = [sys.executable, "-m", "physfield.cli", "report", str(run)]
    result = subprocess.run(cmd, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    page = (run / "report.html").read_text()
    assert "Best and mean fitness per generation" in page and "[evolution]" in page
    assert "random genomes" in page and "physfield evolve --config" in page
    assert not (run / "figures").exists()  # the page carries its figures
    check_in_browser(run / "report.html", tmp_path)
