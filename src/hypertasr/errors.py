"""The one error type for bad input to a stage.

A params file that does not fit the schema, a task or variant that does not exist, a demo file that
is truncated or corrupt: each raises a subclass of ``InputError`` whose message names the key or the
file. ``hypertasr.stage.run`` turns it into one line on stderr and exit status 2, before any output
is touched.
"""


class InputError(Exception):
    """Bad input: the message says what is wrong and where (a params key or a file)."""
