import sys

from eemc.cli import main

sys.exit(main())
