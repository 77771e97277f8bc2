"""The command line: python/shoal-post SUBCOMMAND ... (or /usr/bin/python3 -m shoal_post with
python/ on PYTHONPATH). `python/shoal-post SUBCOMMAND --help` describes each.

Exit status: 0 success, 1 unreadable or missing data (the message names the file), 2 a usage error.
"""
import argparse
import importlib
import os
import sys

# subcommand -> (module, add_arguments, main, one line of help); modules are imported when used,
# so that e.g. `show` needs no matplotlib.
COMMANDS = {
    "show": ("show", "add_arguments", "main", "what a results folder holds, or one value of its summary"),
    "plot-timeseries": ("plots.timeseries", "add_arguments", "main",
                        "energy, wall forces and the last frame of any run (energy.png, walls.png, snapshot.png)"),
    "plot-collapse": ("plots.collapse", "add_arguments", "main",
                      "front and height vs time, final deposit, side views of a collapse"),
    "plot-fronts": ("plots.fronts", "add_arguments", "main", "the fronts of several collapses on one chart"),
    "plot-strain": ("plots.strain", "add_arguments", "main",
                    "shear and volumetric strain of a collapse since its gate opened"),
    "plot-pore-pressure": ("plots.pore_pressure", "add_arguments", "main",
                           "excess pore pressure at the probes, pressure and effective-stress maps"),
    "plot-permeability": ("plots.permeability", "add_arguments", "main", "local permeability at the probes vs time"),
    "plot-breaching": ("plots.breaching", "add_arguments", "main",
                       "shoal analyze --breaching: excess pressure ahead of the face vs You et al. (2012)"),
    "plot-rheology": ("plots.rheology", "add_arguments", "main",
                      "mu(I), mu(I_v), mu(K) of collapses from shoal analyze folders"),
    "plot-triaxial": ("plots.triaxial", "add_arguments", "main", "triaxial unloading (E) and drained shear (beta)"),
    "column-packing": ("packing", "column_arguments", "column_main",
                       "bulk packing fraction of a collapsing column's back region per frame"),
    "packing-stats": ("packing", "stats_arguments", "stats_main",
                      "contacts, coordination and rattlers of a packing or a frame"),
    "store-packing": ("packing", "store_arguments", "store_main",
                      "a finished preparation's packing, compact, for committing"),
    "check-xdmf": ("xdmf", "add_arguments", "main", "check .xmf files against the HDF5 datasets they name"),
}


def main(argv=None):
    argv = sys.argv[1:] if argv is None else list(argv)
    listing = "\n".join("  %-19s %s" % (name, spec[3]) for name, spec in COMMANDS.items())
    top = argparse.ArgumentParser(
        prog="shoal-post", formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Post-processing of shoal results folders (shoal run --out RESULTS).",
        epilog="subcommands:\n%s\n\n`shoal-post SUBCOMMAND --help` describes one. Run with Debian's "
               "/usr/bin/python3 (numpy, h5py, matplotlib)." % listing)
    top.add_argument("command", metavar="SUBCOMMAND", choices=list(COMMANDS), help="one of the subcommands below")
    top.add_argument("args", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    ns = top.parse_args(argv)
    module, add, run, help_text = COMMANDS[ns.command]
    try:
        mod = importlib.import_module("shoal_post." + module)
    except ImportError as error:  # e.g. a python without Debian's python3-matplotlib / python3-h5py
        sys.stderr.write("shoal-post %s: needs numpy, h5py and matplotlib (%s); run it with /usr/bin/python3\n"
                         % (ns.command, error))
        return 2
    sub = argparse.ArgumentParser(prog="shoal-post " + ns.command, description=mod.__doc__ or help_text,
                                  formatter_class=argparse.RawDescriptionHelpFormatter)
    getattr(mod, add)(sub)
    args = sub.parse_args(ns.args)
    from .results import DataError

    try:
        return getattr(mod, run)(args)
    except BrokenPipeError:  # e.g. `| head`: stop quietly
        sys.stdout = open(os.devnull, "w")
        return 0
    except (DataError, OSError, KeyError, ValueError) as error:
        message = "missing %s" % error if isinstance(error, KeyError) else str(error)
        sys.stderr.write("shoal-post %s: %s\n" % (ns.command, message))
        return 1
