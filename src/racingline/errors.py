"""The one exception type for a user's mistake (bad file, bad option, bad value).

The CLI turns it into a single line on stderr and a non-zero exit, never a traceback; the
message always names the file (and line or field where there is one) and what is wrong.
"""

from __future__ import annotations


class InputError(ValueError):
    """A user's input is wrong; ``str(err)`` is the one-line message to show."""
