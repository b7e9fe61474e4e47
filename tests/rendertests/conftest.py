"""The back-ends under test (tests/queue's ``deploy``: embedded and Celery on a private
redis-server) and the browser fixtures (tests/browser) for the HTML report."""

from tests.browser.conftest import chrome  # noqa: F401
from tests.queue.conftest import deploy  # noqa: F401
