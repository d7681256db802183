import sys

from replaycore.cli import main

sys.exit(main())
