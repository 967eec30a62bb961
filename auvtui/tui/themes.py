"""Themes for 16-colour terminals, written with ANSI colour names."""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

from textual.theme import Theme

if TYPE_CHECKING:  # pragma: no cover
    from collections.abc import Mapping

ANSI_DARK = Theme(
    name="ansi-dark",
    ansi=True,
    dark=True,
    primary="ansi_bright_cyan",
    secondary="ansi_bright_blue",
    accent="ansi_bright_magenta",
    warning="ansi_bright_yellow",
    error="ansi_bright_red",
    success="ansi_bright_green",
    foreground="ansi_default",
    background="ansi_default",
    surface="ansi_default",
    panel="ansi_default",
    boost="ansi_default",
    variables={
        "ansi-background": "ansi_black",
        "ansi-foreground": "ansi_white",
        "block-cursor-foreground": "ansi_black",
        "block-cursor-background": "ansi_bright_cyan",
        "input-cursor-background": "ansi_white",
        "input-cursor-foreground": "ansi_black",
        "border-blurred": "ansi_bright_black",
        "footer-key-foreground": "ansi_bright_cyan",
    },
)

ANSI_LIGHT = Theme(
    name="ansi-light",
    ansi=True,
    dark=False,
    primary="ansi_blue",
    secondary="ansi_cyan",
    accent="ansi_magenta",
    warning="ansi_yellow",
    error="ansi_red",
    success="ansi_green",
    foreground="ansi_default",
    background="ansi_default",
    surface="ansi_default",
    panel="ansi_default",
    boost="ansi_default",
    variables={
        "ansi-background": "ansi_white",
        "ansi-foreground": "ansi_black",
        "block-cursor-foreground": "ansi_white",
        "block-cursor-background": "ansi_blue",
        "input-cursor-background": "ansi_black",
        "input-cursor-foreground": "ansi_white",
        "border-blurred": "ansi_white",
        "footer-key-foreground": "ansi_blue",
    },
)

# NO_COLOR: Textual drops every colour; what shows focus and selection is the
# text style (reverse for cursors, bold for keys and titles, underline for links)
NO_COLOR_THEME = Theme(
    name="no-color",
    ansi=True,
    dark=True,
    primary="ansi_default",
    secondary="ansi_default",
    accent="ansi_default",
    warning="ansi_default",
    error="ansi_default",
    success="ansi_default",
    foreground="ansi_default",
    background="ansi_default",
    surface="ansi_default",
    panel="ansi_default",
    boost="ansi_default",
    variables={
        "ansi-background": "ansi_default",
        "ansi-foreground": "ansi_default",
        "block-cursor-text-style": "reverse bold",
        "block-cursor-blurred-text-style": "reverse",
        "block-cursor-foreground": "ansi_default",
        "block-cursor-background": "ansi_default",
        "input-cursor-text-style": "reverse",
        "input-selection-background": "ansi_default",
        "footer-key-foreground": "ansi_default",
        "button-focus-text-style": "reverse bold",
        "border-blurred": "ansi_default",
    },
)

DEFAULT_THEME = "textual-dark"
THEME_CYCLE = (DEFAULT_THEME, "ansi-dark", "ansi-light")


def no_color(environ: Mapping[str, str] = os.environ) -> bool:
    """NO_COLOR is set (as Textual reads it: present, whatever its value)."""
    return "NO_COLOR" in environ


def initial_theme(environ: Mapping[str, str] = os.environ) -> str:
    """The no-color theme when NO_COLOR is set, else the default."""
    return NO_COLOR_THEME.name if no_color(environ) else DEFAULT_THEME
