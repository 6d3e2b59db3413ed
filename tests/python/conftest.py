import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_addoption(parser):
    parser.addoption(
        "--random-cases",
        type=int,
        default=20,
        help="size of randomised engine checks (larger for a longer, deeper run)",
    )


@pytest.fixture
def random_cases(request) -> int:
    return request.config.getoption("--random-cases")
