"""Report rendering: tables and figures."""
