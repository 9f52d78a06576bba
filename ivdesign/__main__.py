import sys

from ivdesign.cli import main

sys.exit(main())
