// Point-to-point exchange of Kokkos Views in the execution space's memory.
//
// Send and receive buffers live where the kernels that pack and unpack them run. On a CPU
// backend (host memory) MPI reads and writes them in place. On a GPU backend the switch is the
// build's: with SHOAL_DEVICE_AWARE_MPI (a CUDA- or ROCm-aware MPI) the device pointers go to MPI
// directly; without it the buffers go through host mirrors, one copy each way. This process's
// own segment (periodic images of its own grains) is a device copy either way.
#pragma once

#include <stdexcept>
#include <vector>

#include <Kokkos_Core.hpp>

#include "parallel/communicator.hpp"

namespace shoal::parallel {

/// recv's segment from each process s (recv_count[s] values, segments in process order) gets
/// what s put in its send segment for this process (send_count[r] values for process r).
template <class ExecSpace, class MemorySpace>
void exchange_views(const ExecSpace& space, const Communicator& comm, const Kokkos::View<double*, MemorySpace>& send,
                    const std::vector<int>& send_count, const Kokkos::View<double*, MemorySpace>& recv,
                    const std::vector<int>& recv_count) {
  const int me = comm.rank();
  std::size_t own_send = 0, own_recv = 0;
  for (int r = 0; r < me; ++r) {
    own_send += std::size_t(send_count[std::size_t(r)]);
    own_recv += std::size_t(recv_count[std::size_t(r)]);
  }
  const std::size_t own = std::size_t(send_count[std::size_t(me)]);
  if (own != std::size_t(recv_count[std::size_t(me)]))
    throw std::logic_error("shoal::parallel: exchange_views: this process's own segment differs in size");
  auto copy_own = [&] {
    if (own == 0) return;
    Kokkos::deep_copy(space, Kokkos::subview(recv, std::make_pair(own_recv, own_recv + own)),
                      Kokkos::subview(send, std::make_pair(own_send, own_send + own)));
  };
  constexpr bool host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, MemorySpace>::accessible;
  space.fence();  // the packing kernels are done before MPI reads the buffer
  if (host || device_aware_mpi()) {
    comm.exchange(send.data(), send_count, recv.data(), recv_count);
    copy_own();
    space.fence();
    return;
  }
  auto hs = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), send);
  auto hr = Kokkos::create_mirror_view(recv);
  comm.exchange(hs.data(), send_count, hr.data(), recv_count);
  Kokkos::deep_copy(space, recv, hr);
  copy_own();
  space.fence();
}

/// Element-wise sum over every process of a contiguous View of doubles, in place (rank order:
/// every process gets the same bits). A View in device memory goes through a host mirror.
template <class ExecSpace, class View>
void sum_over_processes(const ExecSpace& space, const View& v, const Communicator& comm = world()) {
  if (comm.size() == 1) return;
  if (!v.span_is_contiguous()) throw std::logic_error("shoal::parallel: sum_over_processes needs a contiguous View");
  space.fence();  // the kernels that filled it are done
  constexpr bool host = Kokkos::SpaceAccessibility<Kokkos::HostSpace, typename View::memory_space>::accessible;
  if constexpr (host) {
    comm.sum(v.data(), static_cast<int>(v.span()));
  } else {
    auto h = Kokkos::create_mirror_view_and_copy(Kokkos::HostSpace(), v);
    comm.sum(h.data(), static_cast<int>(h.span()));
    Kokkos::deep_copy(space, v, h);
  }
}

}  // namespace shoal::parallel
