"""Sessions: the session file's model and checks (session), reading and saving sessions
and vehicles (files), log entries (logentry), the export of simulated runs as logs
(logexport), a session's estimated peak memory (footprint) and the size of a log read
without parsing it (logprobe).

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "session": (
            "Session",
            "default_session",
            "session_from_dict",
        ),
        "files": (
            "load_session",
            "save_session",
            "load_vehicle",
            "load_session_vehicle",
            "list_examples",
            "example_path",
            "available_vehicles",
        ),
        "logentry": (
            "LogEntry",
            "is_log",
        ),
        "footprint": (
            "estimate_session",
            "check_session_memory",
        ),
        "logprobe": ("probe_log",),
        "logexport": (
            "export_session_logs",
            "write_log_csv",
        ),
    },
)
