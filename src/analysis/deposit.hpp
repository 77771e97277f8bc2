// Where a granular deposit ends, read from the deposit itself rather than from the
// furthest grain (a lone bouncing or rolling grain must not count): the runout rule of the
// column collapses (scene section [runout]).
#pragma once

#include <vector>

#include "dem/dem_system.hpp"

namespace shoal::analysis {

struct DepositProfile {
  double front = 0;   ///< far edge of the contiguous deposit at least `threshold` thick [m]
  double height = 0;  ///< highest grain top (y + r along the gravity axis) [m]
  std::vector<double> thickness;  ///< deposit thickness per bin [m] (solid volume / (bin area * packing))
  double bin = 0;                 ///< bin width [m], bins start at the domain's lower bound
};

/// Deposit thickness along `flow_axis` in bins of width `bin`: the solid volume of each bin
/// over (bin x domain width across) divided by `packing` (the deposit's packing fraction);
/// the front is the far edge of the contiguous run of bins at least `threshold` thick that
/// starts at the thickest bin and goes downstream (+flow_axis). `up_axis` is the vertical
/// axis. With `median_bins` > 1 (odd) the walk reads the thickness median-filtered over that
/// many bins: a thin edge of scattered grains then no longer moves the front by several bins
/// from one sample to the next when one bin dips below the threshold, and a sharp edge stays
/// where it is (a median filter keeps steps; a moving average would push them outward).
/// The bin volumes and the height are global sums and maxima (parallel::world()).
template <class ExecSpace>
DepositProfile deposit_profile(dem::DemSystem<ExecSpace>& dem, int flow_axis, int up_axis, double bin,
                               double packing, double threshold, int median_bins = 1);

}  // namespace shoal::analysis
