"""``python -m admissible_energy.studies.cli``: the command line (as ``admissible``)."""

from admissible_energy.studies.cli import main

raise SystemExit(main())
