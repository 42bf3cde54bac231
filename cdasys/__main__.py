import sys

from cdasys.cli import main

sys.exit(main())
