// What a particle run does besides stepping its systems: every output, measurement, stop
// rule and protocol of `shoal run` is an Observer that the Simulation calls at fixed points
// of its loop. Each observer owns its part of the results: its timeseries.csv columns, its
// checkpoint keys (one prefix each), its keys of summary.json and its own files.
//
// One step of the loop, and the hooks it calls on every observer in the list's order:
//
//   before_step  -> the systems step -> after_step
//   on a log row: sample (adds the row's columns) -> the row is written -> after_log
//   end_step     (particle frames, the checkpoint written beside them)
//
// and around the loop: start (t = 0 outputs, or the re-listing of a restart's frames),
// finish (the last outputs of a run that did not fail), save / restore (checkpoint.bin) and
// summary. The order of the list is part of the results: the Simulation documents it where
// it builds the list.
#pragma once

#include <cstdint>
#include <iomanip>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>

#include "dem/dem_system.hpp"
#include "io/checkpoint.hpp"

namespace shoal::sim {

template <class ExecSpace>
class Simulation;

/// One row of timeseries.csv while it is made: the DEM diagnostics (global values, the same
/// on every process) and the text of the row so far, to which observers add their columns.
struct LogRow {
  dem::Diagnostics diagnostics;
  std::ostringstream text;
  LogRow() { text << std::setprecision(10); }
  /// Appends one column's value (",value").
  void add(double value) { text << ',' << value; }
};

template <class ExecSpace>
class Observer {
 public:
  using Sim = Simulation<ExecSpace>;
  virtual ~Observer() = default;

  /// Names of the columns this observer adds to timeseries.csv (",a,b"), in sample()'s order.
  virtual void columns(std::string& /*header*/) const {}
  /// Before the first step: the outputs at t = 0 (a restart: the re-listing of its frames).
  virtual void start(Sim& /*sim*/) {}
  /// Before each step (servo walls, drives).
  virtual void before_step(Sim& /*sim*/) {}
  /// After each step, before its log row (outputs at their own interval).
  virtual void after_step(Sim& /*sim*/) {}
  /// While a log row is made: samples the state and adds this observer's columns to the row.
  virtual void sample(Sim& /*sim*/, LogRow& /*row*/) {}
  /// After a log row of the loop is written: measurements and decisions (Sim::stop, Sim::fail).
  virtual void after_log(Sim& /*sim*/, const LogRow& /*row*/) {}
  /// What a run that may end before t_end waits for, for the progress line ("" for nothing).
  virtual std::string progress_note(const Sim& /*sim*/) const { return {}; }
  /// At the end of each step (particle frames and the checkpoint beside them).
  virtual void end_step(Sim& /*sim*/) {}
  /// After the last step of a run that did not fail: the final outputs.
  virtual void finish(Sim& /*sim*/) {}
  /// This observer's checkpoint keys.
  virtual void save(io::Checkpoint& /*c*/) const {}
  virtual void restore(const io::Checkpoint& /*c*/, Sim& /*sim*/) {}
  /// Adds this observer's keys to summary.json.
  virtual void summary(nlohmann::json& /*j*/, Sim& /*sim*/) {}
};

}  // namespace shoal::sim
