"""Bundled vehicle files; installed as the package data folder ``auvtui.models``."""
