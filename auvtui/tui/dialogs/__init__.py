"""The TUI's dialogs and forms (modal screens)."""

from .base import Check, ChoiceDialog, ConfirmDialog, Dialog, FieldError, FormDialog, NumberDialog
from .log import AUTO_FORMAT, LOG_ROLES, LogDialog, mapping_text, parse_mapping
from .maneuver import (
    LIST_PLACEHOLDER,
    PLANES,
    FieldList,
    FieldSpec,
    ManeuverDialog,
    field_spec,
    field_text,
    maneuver_fields,
    parse_field,
)
from .settings import (
    KNOT,
    Setting,
    SettingsDialog,
    identification_settings,
    preset_help,
    read_setting,
    session_settings,
    setting_text,
    shown_speed_kn,
)

__all__ = [
    "AUTO_FORMAT",
    "Check",
    "ChoiceDialog",
    "ConfirmDialog",
    "Dialog",
    "FieldError",
    "FieldList",
    "FieldSpec",
    "FormDialog",
    "KNOT",
    "LIST_PLACEHOLDER",
    "LOG_ROLES",
    "LogDialog",
    "ManeuverDialog",
    "NumberDialog",
    "PLANES",
    "Setting",
    "SettingsDialog",
    "field_spec",
    "field_text",
    "identification_settings",
    "maneuver_fields",
    "mapping_text",
    "parse_field",
    "parse_mapping",
    "preset_help",
    "read_setting",
    "session_settings",
    "setting_text",
    "shown_speed_kn",
]
