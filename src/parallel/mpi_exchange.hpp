#pragma once
// The box split into slabs along x over MPI ranks: fluid::Exchange with MPI (OpenMPI), and the
// MPI session of a process that mpirun started. Only built when CMake finds MPI
// (RBCFLOW_HAVE_MPI); everything else in rbcflow sees fluid::Exchange alone.
#include <memory>
#include <vector>

#include "fluid/exchange.hpp"

namespace parallel {

// True when this process was started by mpirun or a batch system's launcher (so that a plain
// `rbcflow run` never initialises MPI).
bool launched_by_mpirun();

class MpiExchange final : public fluid::Exchange {
 public:
  MpiExchange();  // MPI_COMM_WORLD; MPI must be initialised
  int rank() const override { return rank_; }
  int ranks() const override { return ranks_; }
  void halo(const fluid::Box& box, std::span<lattice::real* const> fields) override;
  void sum(std::span<double> v) override;
  double max(double v) override;
  void gather(const fluid::Box& box, std::span<const fluid::Field* const> local,
              std::span<fluid::Field* const> whole) override;
  std::string broadcast(const std::string& s) override;

 private:
  int rank_ = 0, ranks_ = 1;
  std::vector<lattice::real> send_, recv_;  // reused buffers (the fields' precision)
};

// MPI_Init on construction when launched_by_mpirun(), MPI_Finalize on destruction. exchange()
// is null when MPI is not running or runs on one rank (the box is then never split).
class Session {
 public:
  Session(int& argc, char**& argv);
  ~Session();
  Session(const Session&) = delete;
  Session& operator=(const Session&) = delete;
  int rank() const { return exchange_ ? exchange_->rank() : 0; }
  fluid::Exchange* exchange() { return exchange_ && exchange_->ranks() > 1 ? exchange_.get() : nullptr; }

 private:
  bool initialised_ = false;
  std::unique_ptr<MpiExchange> exchange_;
};

}  // namespace parallel
