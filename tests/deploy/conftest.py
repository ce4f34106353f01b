"""Fixtures of the deploy tests: ``server_image`` (tests/deploy/server_image.py).

Under pytest-xdist every test that uses it goes to one worker (``--dist loadgroup``, as
``make test`` runs): the others need not wait on the lock while the first one builds it.
"""

import pytest
from server_image import server_image  # noqa: F401  (a fixture, offered to every deploy test)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        if "server_image" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.xdist_group("server-image"))
