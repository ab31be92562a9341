"""`python -m modevolve.cli`: the console script."""

from modevolve.cli import main

main()
