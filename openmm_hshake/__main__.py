"""``python -m openmm_hshake`` runs the command-line interface."""

from .cli import main

raise SystemExit(main())
