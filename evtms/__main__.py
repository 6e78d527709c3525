import sys

from evtms.app.cli import main

sys.exit(main())
