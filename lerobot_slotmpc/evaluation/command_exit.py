"""End an evaluation command whose work is done without Python's interpreter teardown.

The commands here read LeRobotDatasets through PyArrow, whose worker threads can abort a finishing
interpreter with "terminate called without an active exception" (SIGABRT; apache/arrow#34314,
huggingface/datasets#7566). The pipeline then saw a results page that had been written as a failed step
(CI, stop 38). After a command returns, its output is flushed and the process ends at once, so no
library's threads or static destructors run; a command that raises still ends through the usual path,
with its traceback and a non-zero status.
"""

import logging
import os
import sys
from collections.abc import Callable
from typing import NoReturn


def run_then_exit(main: Callable[[], None]) -> NoReturn:
    """Run `main`, flush stdout, stderr and logging, and end the process with status 0."""
    main()
    logging.shutdown()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)
