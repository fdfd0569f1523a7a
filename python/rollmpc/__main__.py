import sys

from rollmpc.cli import main

sys.exit(main())
