"""One ``run_<stage>`` body per DVC stage, each in its own module; ``stages/<stage>.py`` parses the
command line, loads params (``hypertasr.stage``) and calls it.  A body composes the libraries
below it and decides what goes where on disk; it holds no library code of its own."""
