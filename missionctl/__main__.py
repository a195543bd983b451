"""Allow ``python -m missionctl``."""

from missionctl.cli import main

main()
