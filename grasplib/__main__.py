import sys

from grasplib.cli import main

sys.exit(main())
