import sys

from chatterlab.cli import main

sys.exit(main())
