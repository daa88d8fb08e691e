"""The ``tapjax`` command line (layer 5; a user of the public API only)."""

from .main import build_parser as build_parser, main as main
