"""Themes for 16-colour terminals, written with ANSI colour names."""

from __future__ import annotations

import os

from textual.theme import Theme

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

DEFAULT_THEME = "textual-dark"
THEME_CYCLE = (DEFAULT_THEME, "ansi-dark", "ansi-light")


def initial_theme(environ=os.environ) -> str:
    """The ansi theme when NO_COLOR is set (any non-empty value), else the default."""
    return "ansi-dark" if environ.get("NO_COLOR") else DEFAULT_THEME
