"""Files on disk: atomic writes (fileio), hardened YAML reading (yamlfile), the output
folder with its lock and manifest (outdir), and the memory available and used (memory).

The names below load their module on first use (:func:`auvtui.lazy_api`)."""

from .. import lazy_api

__getattr__, __all__ = lazy_api(
    __name__,
    {
        "fileio": (
            "atomic_write_text",
            "slug",
            "umask",
        ),
        "yamlfile": (
            "read_yaml",
            "parse_yaml",
            "line_of",
        ),
        "outdir": (
            "OutputFolder",
            "describe_os_error",
        ),
        "memory": (
            "MemoryEstimate",
            "available_bytes",
            "peak_bytes",
        ),
    },
)
