"""granslepc.numerics.threads: the BLAS thread count is set, reported and validated."""
import pytest

from granslepc.errors import InputError
from granslepc.numerics import threads


def test_limit_sets_and_reports_the_blas_threads():
    pytest.importorskip("threadpoolctl")
    try:
        assert all(n == 2 for lib, n in threads.limit(2).items() if lib != "openmp")
        assert all(n == 1 for lib, n in threads.limit(1).items() if lib != "openmp")
    finally:
        threads.limit(1)   # the suite's setting (conftest)


@pytest.mark.parametrize("bad", [0, -1, 1.5, "2"])
def test_bad_thread_count_is_refused(bad):
    with pytest.raises(InputError, match="threads must be an integer >= 1"):
        threads.limit(bad)


def test_cli_default_leaves_an_environment_setting():
    """No --threads and OPENBLAS_NUM_THREADS set: nothing is changed (the batch script's setting stands)."""
    pytest.importorskip("threadpoolctl")
    threads.limit(1)
    assert threads.for_cli(None, {"OPENBLAS_NUM_THREADS": "2"}) == threads.current()
    assert all(n == 1 for lib, n in threads.current().items() if lib != "openmp")
