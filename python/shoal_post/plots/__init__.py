"""The plotting subcommands (one module each; matplotlib with the Agg backend, no display needed).

Each module has add_arguments(parser) and main(args) -> exit status, registered in
shoal_post.cli; every plot prints the paths it wrote, one per line.
"""
import os
import shutil

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (the plot modules import plt from here)


def save(fig, path, written, dpi=110):
    """Saves and closes fig, appends path to written."""
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    written.append(path)
    return path


def copy_to_figures(written, figures, scene):
    """With a --figures folder, copies each PNG to FIGURES/<scene>_<file> and adds the copies."""
    if not figures:
        return written
    os.makedirs(figures, exist_ok=True)
    for path in list(written):
        copy = os.path.join(figures, "%s_%s" % (scene, os.path.basename(path)))
        shutil.copyfile(path, copy)
        written.append(copy)
    return written


def report(written):
    for path in written:
        print(path)
    return 0
