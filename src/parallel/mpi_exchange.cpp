#include "parallel/mpi_exchange.hpp"

#include <mpi.h>

#include <cstdlib>
#include <limits>
#include <stdexcept>

namespace parallel {

bool launched_by_mpirun() {
  for (const char* v : {"OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE", "PMI_RANK"})
    if (std::getenv(v)) return true;
  return false;
}

MpiExchange::MpiExchange() {
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &ranks_);
}

namespace {

const MPI_Datatype mpi_real = sizeof(lattice::real) == sizeof(float) ? MPI_FLOAT : MPI_DOUBLE;

// Copies plane x of each field to buf (fields one after the other, each y + ny z), or back.
void pack(const fluid::Box& b, std::span<lattice::real* const> fields, int x,
          lattice::real* buf) {
  const std::size_t plane = std::size_t(b.ny) * b.nz;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    const lattice::real* f = fields[k];
#pragma omp parallel for schedule(static)
    for (std::size_t yz = 0; yz < plane; ++yz)
      buf[k * plane + yz] = f[std::size_t(x) + std::size_t(b.px) * yz];
  }
}
void unpack(const fluid::Box& b, std::span<lattice::real* const> fields, int x,
            const lattice::real* buf) {
  const std::size_t plane = std::size_t(b.ny) * b.nz;
  for (std::size_t k = 0; k < fields.size(); ++k) {
    lattice::real* f = fields[k];
#pragma omp parallel for schedule(static)
    for (std::size_t yz = 0; yz < plane; ++yz)
      f[std::size_t(x) + std::size_t(b.px) * yz] = buf[k * plane + yz];
  }
}

}  // namespace

void MpiExchange::halo(const fluid::Box& box, std::span<lattice::real* const> fields) {
  const std::size_t plane = std::size_t(box.ny) * box.nz, n = plane * fields.size();
  const int left = (rank_ + ranks_ - 1) % ranks_, right = (rank_ + 1) % ranks_;
  send_.resize(n);
  recv_.resize(n);
  // My first owned plane is the left slab's upper ghost; the right slab's is mine.
  pack(box, fields, box.x_begin(), send_.data());
  MPI_Sendrecv(send_.data(), int(n), mpi_real, left, 1, recv_.data(), int(n), mpi_real, right,
               1, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  unpack(box, fields, box.nx - 1, recv_.data());
  // My last owned plane is the right slab's lower ghost.
  pack(box, fields, box.x_end() - 1, send_.data());
  MPI_Sendrecv(send_.data(), int(n), mpi_real, right, 2, recv_.data(), int(n), mpi_real, left,
               2, MPI_COMM_WORLD, MPI_STATUS_IGNORE);
  unpack(box, fields, 0, recv_.data());
}

void MpiExchange::sum(std::span<double> v) {
  // Reduce, then broadcast: every rank holds rank 0's bits (an all-reduce need not).
  if (rank_ == 0) {
    MPI_Reduce(MPI_IN_PLACE, v.data(), int(v.size()), MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
  } else {
    MPI_Reduce(v.data(), nullptr, int(v.size()), MPI_DOUBLE, MPI_SUM, 0, MPI_COMM_WORLD);
  }
  MPI_Bcast(v.data(), int(v.size()), MPI_DOUBLE, 0, MPI_COMM_WORLD);
}

double MpiExchange::max(double v) {
  double m = v;
  MPI_Allreduce(&v, &m, 1, MPI_DOUBLE, MPI_MAX, MPI_COMM_WORLD);
  return m;
}

void MpiExchange::gather(const fluid::Box& box, std::span<const fluid::Field* const> local,
                         std::span<fluid::Field* const> whole) {
  const lattice::Slab& s = box.slab;
  const std::size_t plane = std::size_t(box.ny) * box.nz, nf = local.size();
  if (double(nf) * double(plane) * double(s.period) > double(std::numeric_limits<int>::max())) {
    throw std::runtime_error("the box is too large to gather its fields on rank 0 (more than 2^31 "
                             "values; docs/running-on-a-cluster.md, limits)");
  }
  // Each slab sends its owned nodes, field after field, in the order (x, y, z) of its slab.
  send_.resize(nf * plane * std::size_t(s.count));
  std::size_t k = 0;
  for (const fluid::Field* f : local)
    for (std::size_t yz = 0; yz < plane; ++yz)
      for (int x = box.x_begin(); x < box.x_end(); ++x)
        send_[k++] = (*f)[std::size_t(x) + std::size_t(box.px) * yz];
  std::vector<int> counts, offsets;
  if (rank_ == 0) {
    for (int r = 0; r < ranks_; ++r) {
      offsets.push_back(r == 0 ? 0 : offsets.back() + counts.back());
      counts.push_back(int(nf * plane) * (s.begin[std::size_t(r) + 1] - s.begin[std::size_t(r)]));
    }
    recv_.resize(std::size_t(offsets.back() + counts.back()));
  }
  MPI_Gatherv(send_.data(), int(send_.size()), mpi_real, recv_.data(), counts.data(),
              offsets.data(), mpi_real, 0, MPI_COMM_WORLD);
  if (rank_ != 0) return;
  const std::size_t nxw = std::size_t(fluid::row_pitch(s.period));  // the whole box's pitch
  for (int r = 0; r < ranks_; ++r) {
    const int x0 = s.begin[std::size_t(r)], width = s.begin[std::size_t(r) + 1] - x0;
    const lattice::real* in = recv_.data() + offsets[std::size_t(r)];
    for (std::size_t f = 0; f < nf; ++f)
      for (std::size_t yz = 0; yz < plane; ++yz)
        for (int x = 0; x < width; ++x)
          (*whole[f])[std::size_t(x0 + x) + nxw * yz] = *in++;
  }
}

std::string MpiExchange::broadcast(const std::string& s) {
  std::string out = s;
  unsigned long n = out.size();
  MPI_Bcast(&n, 1, MPI_UNSIGNED_LONG, 0, MPI_COMM_WORLD);
  out.resize(n);
  MPI_Bcast(out.data(), int(n), MPI_CHAR, 0, MPI_COMM_WORLD);
  return out;
}

Session::Session(int& argc, char**& argv) {
  if (!launched_by_mpirun()) return;
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);  // OpenMP threads, MPI on one
  initialised_ = true;
  exchange_ = std::make_unique<MpiExchange>();
}

Session::~Session() {
  exchange_.reset();
  if (initialised_) MPI_Finalize();
}

}  // namespace parallel
