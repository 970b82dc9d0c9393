"""Open reports/index.html (built from the fixture) in headless Chromium: every image decodes
(naturalWidth > 0), every table renders, and a screenshot is taken."""

import shutil
import subprocess

import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

_CHECK = """<script>
window.addEventListener('load', () => {
  const imgs = [...document.images];
  const bad = imgs.filter(i => !(i.complete && i.naturalWidth > 0)).length;
  const tables = [...document.querySelectorAll('table')].filter(t => t.rows.length > 1).length;
  const m = document.createElement('div');
  m.id = 'check';
  m.textContent = `images=${imgs.length} broken=${bad} tables=${tables}`;
  document.body.appendChild(m);
});
</script></body>"""


def _chromium(*args, timeout=60):
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--no-first-run",
                           "--disable-dev-shm-usage", "--virtual-time-budget=5000", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (scripts/setup.sh installs it)")
def test_page_loads_in_chromium(report_dir, tmp_path):
    page = (report_dir / "index.html").read_text()
    n_img, n_tab = page.count("<img "), page.count("<table")
    probe = tmp_path / "probe.html"
    probe.write_text(page.replace("</body>", _CHECK, 1))
    dom = _chromium("--dump-dom", probe.as_uri()).stdout
    assert f'<div id="check">images={n_img} broken=0 tables={n_tab}</div>' in dom, dom[-500:]
    assert n_img >= 6 and n_tab >= 10
    shot = tmp_path / "page.png"
    _chromium(f"--screenshot={shot}", "--window-size=1400,2400", (report_dir / "index.html").as_uri())
    assert shot.is_file() and shot.stat().st_size > 10_000


_WIDTHS = """<script>
window.addEventListener('load', () => {
  const wide = [...document.querySelectorAll('table')].filter(t => t.scrollWidth > t.clientWidth + 1)
    .map(t => `${t.id || '?'}:${t.scrollWidth}>${t.clientWidth}`);
  const m = document.createElement('div');
  m.id = 'widths';
  m.textContent = `wide=[${wide.join(',')}]`;
  document.body.appendChild(m);
});
</script></body>"""


@pytest.mark.skipif(CHROMIUM is None, reason="chromium not installed (scripts/setup.sh installs it)")
def test_tables_fit_a_1400_px_window(report_dir, tmp_path):
    """No table scrolls sideways at a common laptop width: the claims table's verdict column and
    the per-task columns stay in view (headers break after underscores, claim texts wrap)."""
    probe = tmp_path / "widths.html"
    probe.write_text((report_dir / "index.html").read_text().replace("</body>", _WIDTHS, 1))
    dom = _chromium("--window-size=1400,2400", "--dump-dom", probe.as_uri()).stdout
    assert '<div id="widths">wide=[]</div>' in dom, dom[dom.find('<div id="widths">'):][:400]
