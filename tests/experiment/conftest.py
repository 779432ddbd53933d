from exp_helpers import write  # noqa: F401 - the fixture
