from pathlib import Path

import pytest
from report_fixture import build


@pytest.fixture(scope="session")
def report_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("report")
    build(out)
    return out
