"""``python -m mlg_ros.config``: print (or rewrite) the shipped configuration files."""

import sys

from mlg_ros.config import main

sys.exit(main())
