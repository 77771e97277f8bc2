#include "parallel/communicator.hpp"

namespace shoal::parallel {

namespace {
std::unique_ptr<Communicator>& installed() {
  static std::unique_ptr<Communicator> comm = std::make_unique<SerialCommunicator>();
  return comm;
}
}  // namespace

const Communicator& world() { return *installed(); }

const Communicator& grid_world() {
  static const SerialCommunicator whole_grid;
  return whole_grid;
}

void set_world(std::unique_ptr<Communicator> comm) {
  installed() = comm ? std::move(comm) : std::make_unique<SerialCommunicator>();
}

}  // namespace shoal::parallel
