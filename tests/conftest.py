import pytest


@pytest.fixture(scope="session")
def martin_moyce():
    """Martin & Moyce (1952) surge front: rows of (T, Z/L)."""
    from mpsfloe.validation import martin_moyce as load
    return load()
