"""`make demo`: the push-recovery demo with its defaults (writes demo_out/)."""

import sys

from hip_reflex.eval.demo import main

if __name__ == '__main__':
    sys.exit(main(sys.argv[1:]))
