"""Stage bodies that glue the library together (one function per stage)."""
