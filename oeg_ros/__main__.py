import sys

from oeg_ros.tools.cli import main

sys.exit(main())
