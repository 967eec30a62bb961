"""Textual front end (imported only when the TUI starts)."""
