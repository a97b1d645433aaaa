import sys

from brdfval.cli import main

sys.exit(main())
