"""Headless Chromium for the console tests (Debian's /usr/bin/chromium driven by Playwright)."""
import os
import socket
import tempfile
import urllib.request

CHROMIUM = '/usr/bin/chromium'
ARGS = ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
        '--disable-background-networking', '--disable-component-update', '--disable-sync']
VIEWPORT = {'width': 1366, 'height': 768}
# The screenshots in the README and docs/console.md come from these tests: they are written into
# docs/img with KITE_UPDATE_SCREENSHOTS=1, and otherwise beside the other test output (so a test run
# leaves the work tree as it was).
IMG_DIR = (os.path.join(os.path.dirname(__file__), '..', '..', 'docs', 'img')
           if os.environ.get('KITE_UPDATE_SCREENSHOTS') == '1'
           else os.path.join(tempfile.gettempdir(), 'kite-console-screenshots'))


def launch(playwright):
    return playwright.chromium.launch(executable_path=CHROMIUM, args=ARGS)


def new_page(b):
    # The console's CSP forbids eval; Playwright's wait_for_function evaluates strings, so tests bypass it.
    return b.new_context(viewport=VIEWPORT, bypass_csp=True).new_page()


def screenshot(page, name: str) -> str:
    os.makedirs(IMG_DIR, exist_ok=True)
    path = os.path.abspath(os.path.join(IMG_DIR, f'console-{name}.png'))
    page.screenshot(path=path)
    return path


def free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def served(url: str) -> bool:
    """The console answers 200 on url (it is up)."""
    try:
        return urllib.request.urlopen(url, timeout=2).status == 200
    except OSError:
        return False
