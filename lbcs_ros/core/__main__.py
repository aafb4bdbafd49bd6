# SPDX-License-Identifier: Apache-2.0
"""`python -m lbcs_ros.core`: compile the core's kernels once (the same as `lbcs warm`)."""

import sys

from lbcs_ros.cli.warm import main

sys.exit(main())
