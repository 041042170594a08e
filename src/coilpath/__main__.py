"""``python -m coilpath`` runs the command line."""

from .cli import main

# Guarded so that importing the module (pytest --doctest-modules collects every module) runs nothing.
if __name__ == "__main__":
    main()
