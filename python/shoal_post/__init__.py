"""shoal_post: post-processing of shoal results folders.

One reader for a results folder (`shoal_post.results.Results`: the resolved scene, summary.json,
timeseries.csv, probes.csv, the particle / field / coarse-grained frames, the checkpoint), the
deposit front written once (`shoal_post.deposit`), and one command-line entry with a subcommand
per plot or check (`python/shoal-post --help`, or `/usr/bin/python3 -m shoal_post` with
`python/` on PYTHONPATH).

Runs with Debian's /usr/bin/python3 (3.11: tomllib) and its numpy, h5py and matplotlib;
matplotlib is imported only by the plotting subcommands, h5py only where a frame is read.
"""

__all__ = ["Results", "DataError"]

from .results import DataError, Results  # noqa: E402,F401
