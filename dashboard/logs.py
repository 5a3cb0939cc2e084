"""What the server's log says about people's requests."""

import logging


class OneLineForRefusals(logging.Filter):
    """A refused request (403 for a page a role may not open, 404) is the site working as
    meant: one line with the path, never a traceback. Server errors keep theirs."""

    def filter(self, record: logging.LogRecord) -> bool:
        status = getattr(record, "status_code", None)
        if status is not None and status < 500:
            record.exc_info = None
            record.exc_text = None
        return True
