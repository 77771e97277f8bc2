"""The deposit profile and front of a column collapse, as shoal computes them
(src/dem: DemSystem::deposit_profile; the rule summary.json's runout.definition states).

Along the flow axis the domain is cut into bins of width `bin`; a bin's deposit thickness is the
volume of the grains whose centres lie in it over (bin x domain width across the flow x packing).
The front is the far edge of the contiguous run of bins, walking downstream from the thickest,
whose thickness (median-filtered over `median_bins` bins centred on each, the window cut at the
domain's ends) is at least `threshold`. Grains that rolled away beyond a gap do not move it.

This is the one Python port of that rule: plot-collapse draws its profile, the studies recompute
the front at other thresholds with it.
"""
import math

import numpy as np

from .results import Results, read_particles


def profile(x, r, lo, length, width, bin_m, packing, flow_axis=0):
    """Deposit thickness per bin [m] of grains at centres x (n, 3), radii r: (thickness, edges)."""
    nb = max(1, int(math.ceil(length / bin_m)))
    k = np.clip(np.floor((x[:, flow_axis] - lo) / bin_m).astype(int), 0, nb - 1)
    vol = np.bincount(k, weights=4.0 / 3.0 * np.pi * r ** 3, minlength=nb)
    return vol / (bin_m * width * packing), lo + bin_m * np.arange(nb + 1)


def filtered(thickness, median_bins):
    """The thickness median-filtered over median_bins bins centred on each (cut at the ends; an
    even window takes the mean of its middle two, as numpy's median does)."""
    half = max(0, int(median_bins) // 2)
    if half == 0:
        return np.asarray(thickness, dtype=float)
    n = len(thickness)
    return np.array([np.median(thickness[max(0, c - half):min(n, c + half + 1)]) for c in range(n)])


def front_bin(thickness, threshold, median_bins=1):
    """Index of the first bin past the front: from the thickest bin downstream while the filtered
    thickness is >= threshold."""
    filt = filtered(thickness, median_bins)
    i = int(np.argmax(thickness))
    while i < len(thickness) and filt[i] >= threshold:
        i += 1
    return i


class Rule:
    """The deposit rule of one run: its bins, packing, threshold, median filter and geometry,
    from summary.json's `runout` (or the resolved scene of a run still going) and the domain."""

    def __init__(self, results):
        if not isinstance(results, Results):
            results = Results(results)
        ro = results.runout()
        box = results.domain_box()
        if box is None:
            raise ValueError("%s: no domain box in the resolved scene" % results.folder)
        self.results = results
        self.flow = ro["flow_axis"]
        self.up = ro["up_axis"]
        across = 3 - self.flow - self.up
        self.lo = float(box[0][self.flow])
        self.length = float(box[1][self.flow] - box[0][self.flow])
        self.width = float(box[1][across] - box[0][across])
        self.origin = ro["origin_m"]
        self.column_length = ro["column_length_m"]
        self.column_height = ro["column_height_m"]
        self.bin = ro.get("bin_m")
        self.packing = ro.get("packing", 0.6)
        self.threshold = ro.get("threshold_m")
        self.median_bins = int(ro.get("median_bins", 1))

    def _check(self, d_mean=None):
        if self.bin is None:  # a scene that leaves the bin to the packing's mean diameter
            if d_mean is None:
                raise ValueError("runout.bin unknown (no summary.json) and no frame to take it from")
            self.bin = d_mean
        if self.threshold is None:
            self.threshold = 0.5 * self.bin

    def profile(self, x, r):
        """(thickness, edges) of grains at x, r."""
        self._check(2.0 * float(np.mean(r)) if len(r) else None)
        return profile(x, r, self.lo, self.length, self.width, self.bin, self.packing, self.flow)

    def front(self, x, r, threshold=None, median_bins=None):
        """The front position [m] of grains at x, r (threshold [m] and median_bins default to the run's)."""
        thick, edges = self.profile(x, r)
        i = front_bin(thick, self.threshold if threshold is None else threshold,
                      self.median_bins if median_bins is None else median_bins)
        return self.lo + i * self.bin

    def runout(self, front):
        """L_f / L_i of a front position."""
        return (front - self.origin) / self.column_length

    def frame_runout(self, frame=None, threshold=None, median_bins=None):
        """L_f / L_i recomputed from a particle frame (default: the run's last)."""
        frame = frame or self.results.last_frame()
        if frame is None:
            raise ValueError("%s has no particle frames" % self.results.folder)
        g, _ = read_particles(frame, "position", "radius")
        return self.runout(self.front(g["position"], g["radius"], threshold, median_bins))


def volume_quantile(x, r, q, axis=0):
    """The coordinate along `axis` below which the fraction q of the grains' volume lies."""
    order = np.argsort(x[:, axis])
    cumulative = np.cumsum(r[order] ** 3)
    k = min(int(np.searchsorted(cumulative, q * cumulative[-1])), len(order) - 1)
    return float(x[order][k, axis])
