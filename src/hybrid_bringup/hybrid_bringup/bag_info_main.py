"""``bag_info DIR``: what a rosbag2 bag holds (storage, time span, per-topic type and count).

Prints the facts of :func:`~.bags.info.bag_info` in ``ros2 bag info``'s layout; a folder
that is not a readable bag gets one line naming the problem and exit code 2.
"""

from __future__ import annotations

import argparse
import sys
from typing import List, Optional

from .bags.info import bag_info, format_info
from .errors import BagError


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of ``bag_info``; returns (and exits with) the exit code."""
    parser = argparse.ArgumentParser(
        prog="bag_info", description="Show what a rosbag2 bag (MCAP or SQLite) holds."
    )
    parser.add_argument("bag", help="the bag's folder (with metadata.yaml)")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    try:
        info = bag_info(args.bag)
    except BagError as exc:
        print(f"bag_info: error: {exc}", file=sys.stderr)
        sys.exit(2)
    print(format_info(info))
    return 0


if __name__ == "__main__":
    sys.exit(main())
