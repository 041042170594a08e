"""``python -m coilpath`` runs the command line."""

from .cli import main

main()
