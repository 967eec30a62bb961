"""The TUI's state without Textual: the workspace (the session being edited, its runs,
its recovery file), testable on its own."""
