"""The explorer in a real browser (scripts/test-explorer.sh): Debian's chromium, headless, driven by
Playwright, loads the page of `python -m iss.explore`, moves a handle by typing its coordinates into
the page's controls, and checks that a new converged shape with another energy arrives and is shown.
A screenshot of the moved shape goes to the folder given (results/explorer/explorer-moved.png; one
only: in software WebGL a screenshot costs seconds). Not a pytest module: it starts a server and
a browser, and the test command runs it once, on its own (docs/explorer.md)."""
import argparse
import os
import re
import socket
import subprocess
import sys
import time

from playwright.sync_api import sync_playwright

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.normpath(os.path.join(HERE, "..", ".."))
SHAPE = re.compile(r"shape (\d+): (converged|NOT CONVERGED)[^\n]*?energy ([-0-9.e+]+) J")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_explorer(scene: str, port: int) -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", "iss.explore", scene, "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.time() + 60
    while time.time() < deadline:
        line = proc.stdout.readline()
        if "http://" in line:
            return proc
        if proc.poll() is not None:
            break
    proc.kill()
    raise SystemExit(f"browser_explorer: the explorer did not start: {proc.stdout.read()}")


def shown_shape(page):
    """(number, verdict, energy) of the latest shape the status panel reports."""
    m = SHAPE.search(page.inner_text("body"))
    return (int(m.group(1)), m.group(2), float(m.group(3))) if m else None


def wait_for_shape(page, after: int, what: str, timeout_s: float = 60.0):
    """Waits, in the page, for the status of a converged shape numbered above `after`."""
    try:
        page.wait_for_function(
            """after => { const m = /shape (\\d+): converged/.exec(document.body.innerText);
                          return m !== null && Number(m[1]) > after; }""",
            arg=after, timeout=timeout_s * 1000, polling=100)
    except Exception as e:
        raise AssertionError(f"browser_explorer: timed out waiting for {what}; the page says: {shown_shape(page)}") from e
    return shown_shape(page)


def handle_inputs(page, label: str):
    """The three number inputs of the vector control labelled `label`."""
    row = page.locator(f"text={label}").first.locator("xpath=ancestor::div[.//input][1]")
    inputs = row.locator("input")
    if inputs.count() < 3:
        raise AssertionError(f"browser_explorer: no x, y, z inputs next to '{label}'")
    return [inputs.nth(k) for k in range(3)]


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=os.path.join(ROOT, "studies", "scenes", "case-study-v1.json"))
    ap.add_argument("--chromium", default="/usr/bin/chromium")
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "explorer"))
    args = ap.parse_args()
    os.makedirs(args.out, exist_ok=True)
    t0 = time.time()
    port = free_port()
    server = start_explorer(args.scene, port)
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=args.chromium, headless=True,
                                        args=["--use-angle=swiftshader", "--enable-unsafe-swiftshader"])
            page = browser.new_page(viewport={"width": 1280, "height": 720})
            page.goto(f"http://127.0.0.1:{port}/")
            first = wait_for_shape(page, 0, "the first converged shape")
            loaded = time.time()
            close = page.locator(".mantine-Notification-closeButton")  # viser's note on software WebGL
            if close.count():
                close.first.click()
            # Move handle 1 to variant 2's position (0.45, 0.26, 2.0): other vertices, another equilibrium.
            x, _, _ = handle_inputs(page, "handle 1")
            x.fill("0.45")  # handle 1 from x = 0.10 to 0.45: other vertices, another equilibrium
            x.press("Enter")
            moved = wait_for_shape(page, first[0], "a new converged shape after the handle move")
            assert moved[2] != first[2], f"the moved shape has the first one's energy, {first[2]} J"
            moved_at = time.time()
            page.wait_for_timeout(300)
            page.screenshot(path=os.path.join(args.out, "explorer-moved.png"))
            text = page.inner_text("body")
            assert "interlaced" in text and "reused" in text, "the status table shows which stages were reused"
            browser.close()
    finally:
        server.terminate()
        server.wait(timeout=10)
    print(f"browser_explorer: shape {first[0]} ({first[2]:.9g} J) -> shape {moved[0]} ({moved[2]:.9g} J), "
          f"converged; screenshots in {args.out}; {time.time() - t0:.1f} s (page up after {loaded - t0:.1f} s, "
          f"the moved shape shown {moved_at - loaded:.1f} s later)")
    print("1 passed, 0 failed")
    return 0


if __name__ == "__main__":
    sys.exit(main())
