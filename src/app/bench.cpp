#include "app/bench.hpp"

#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <ostream>
#include <string>
#include <type_traits>
#include <vector>

#include "app/simulation.hpp"
#include "fluid/two_phase.hpp"
#include "io/case.hpp"
#include "io/csv.hpp"
#include "perf/machine.hpp"

namespace app {

namespace {

// Work per node of the fast fluid passes, counted from src/fluid/kernel_fast.cpp (adds,
// multiplies and divides; an FMA counts 2). Bytes: every field a pass reads or writes, once per
// node (neighbours from cache), write-allocate not counted (as the triad's bandwidth).
// The fields' precision sets the bytes (lattice::real); the arithmetic is in double, but for the
// finite-difference passes' in a single build (float: lattice::fd_real).
constexpr double kValue = sizeof(lattice::real);
// (In float the Laplacian sums the 14 differences from the node: 12 flops more, kernel_fast.cpp.)
constexpr double kDerivativesFlops = std::is_same_v<lattice::fd_real, float> ? 252 : 240;
constexpr double kDerivativesBytes = 15 * kValue;  // reads phi, u; writes 11
// The viscous force by columns (kernel_fast.cpp): per node one column's sums (60: 3 products,
// then per corner 3 FMAs into P and 3 signed sums and FMAs into Q), its 4 faces (21) and V from
// the columns on both sides (12).
constexpr double kViscousFlops = 93, kViscousBytes = 10 * kValue;  // reads mu, S; writes V
// Collide and stream: a node's 30 populations from its 18 fields once (about 185: the rest
// particle's two, two speed classes' shared terms, 3 face and 4 corner pairs of opposite
// directions from their even and odd parts), and the pull of 15 of them with their moments (76).
constexpr double kCollideFlops = 260, kCollideBytes = 23 * kValue;  // reads 18, writes 5
// The wall's forcing per step: one interpolation over the (point, node) weights (separable
// weights: 3 values of velocity gathered, 3 multiply-adds), the products with the point operator
// A (per iteration) and one spread: per chunk of 4 columns 4 bytes of offset, 32 of weights and
// 3 x 32 of G read, per nonzero entry 3 multiply-adds (2 flops each).
// The gathers mostly hit cache: an upper bound on bytes, shown as GB/s. Its bound is the loads it
// issues (fluid::wall_forcing_loads) at the rate of loads from L1, not these bytes. (Its static
// data, 13 MB in the paper's box, does come from memory once a step after the fluid's passes;
// docs/performance.md, part 5 (9).)
constexpr double kWallFlopsPerWeight = 6, kWallBytesPerWeight = 3 * kValue;
constexpr double kWallFlopsPerEntry = 6, kWallBytesPerChunk = 4 + 32 + 3 * 32;

using clock_type = std::chrono::steady_clock;
double seconds_since(clock_type::time_point t) {
  return std::chrono::duration<double>(clock_type::now() - t).count();
}

struct Machine {
  perf::Bandwidth bandwidth;
  double fma_gflops;
  double loads_per_s;  // from L1, all threads (perf::measure_load_rate)
};

struct Phase {
  std::string name;
  double seconds = 0;  // per step
  double nodes = 0;    // for MLUPS: every node of the box
  double bytes = 0;    // per step (0: not modelled)
  double flops = 0;    // per step
  double loads = 0;    // per step: load instructions, for a phase bounded by its loads
  double share = 1;    // of the machine's threads it runs on (1 / threads: one thread)
  double given_bound = 0;  // seconds: the bound of a phase of parts, from theirs
  double mlups() const { return nodes / seconds / 1e6; }
  // The bytes at the memory's bandwidth (not for a phase in cache: loads > 0), the flops at the
  // FMA peak, the loads at the rate of loads from L1, of its share of the threads: the largest.
  double bound_seconds(const Machine& m) const {
    if (given_bound > 0) return given_bound;
    const double memory = loads > 0 ? 0.0 : bytes / (m.bandwidth.triad_gbs * 1e9);
    return std::max({memory, flops / (m.fma_gflops * 1e9), loads / m.loads_per_s}) / share;
  }
};

// A drop of the inner fluid in a channel with walls in y and z, driven by a pressure drop.
fluid::Fluid drop_in_channel(const BenchOptions& o) {
  const fluid::Box box(o.nx, o.ny, o.nz, fluid::Face::wall, fluid::Face::wall);
  fluid::FluidParams p;
  p.mu_outer = 3.93e-2;
  p.mu_inner = 9.42e-3;
  p.pressure_drop = 1e-4;
  p.coexistence = fluid::maxwell_construction(p.phase);
  fluid::Fluid fl(box, p);
  const double r = 0.3 * std::min(o.ny, o.nz);
  for (int z = 0; z < o.nz; ++z)
    for (int y = 0; y < o.ny; ++y)
      for (int x = 0; x < o.nx; ++x) {
        const double d =
            std::hypot(x - 0.5 * (o.nx - 1), y - 0.5 * (o.ny - 1), z - 0.5 * (o.nz - 1)) - r;
        fl.now.phi[box.index(x, y, z)] = fluid::interface_profile(p.coexistence, d);
      }
  return fl;
}

// The fields a fluid pass reads, and as many scratch fields (allocated as the fluid's: in huge
// pages, at staggered offsets) as it writes: its streams, for perf::stream_fields.
struct Streams {
  std::vector<const lattice::real*> in;
  std::vector<lattice::real*> out;
};
std::vector<Streams> pass_streams(const fluid::Fluid& fl, std::vector<fluid::Field>& scratch) {
  const fluid::Fields& f = fl.now;
  const fluid::Derived& d = fl.d;
  auto outputs = [&](int count) {
    std::vector<lattice::real*> out;
    for (int j = 0; j < count; ++j)
      out.push_back(scratch[std::size_t(j)].data());
    return out;
  };
  return {// The derivatives' two passes: phi's (gx, gy, gz, chem, mu), u's (S).
          {{f.phi.data()}, outputs(5)},
          {{f.ux.data(), f.uy.data(), f.uz.data()}, outputs(6)},
          // The viscous force: mu and S; V.
          {{d.mu.data(), d.sxx.data(), d.syy.data(), d.szz.data(), d.sxy.data(), d.sxz.data(),
            d.syz.data()},
           outputs(3)},
          // Collide: the state, chem, grad phi, S and V; the next state.
          {{f.phi.data(), f.p.data(), f.ux.data(), f.uy.data(), f.uz.data(), d.chem.data(),
            d.gx.data(), d.gy.data(), d.gz.data(), d.sxx.data(), d.syy.data(), d.szz.data(),
            d.sxy.data(), d.sxz.data(), d.syz.data(), d.vx.data(), d.vy.data(), d.vz.data()},
           outputs(5)}};
}

// One step of the fast kernel's three passes, each timed into seconds[0..2] (derivatives,
// viscous force, collide); the fluid's state moves on as fluid::step's would in a box.
void time_passes(fluid::Fluid& fl, double seconds[3]) {
  auto t0 = clock_type::now();
  fluid::fast::compute_derivatives(fl.box, fl.params, fl.now, fl.d);
  seconds[0] = seconds_since(t0);
  t0 = clock_type::now();
  fluid::fast::compute_viscous_force(fl.box, fl.d);
  seconds[1] = seconds_since(t0);
  t0 = clock_type::now();
  fluid::fast::collide_and_stream(fl.box, fl.params, fl.now, fl.d, fl.next);
  seconds[2] = seconds_since(t0);
  std::swap(fl.now, fl.next);
}

struct FluidTimes {
  std::vector<Phase> passes;   // derivatives, viscous force, collide
  std::vector<Phase> streams;  // each pass's streams alone, right after the passes' steps
  std::size_t read[3] = {}, written[3] = {};  // the fields each pass's streams read and wrote
};

// The three passes of the fast kernel, timed one by one over the steps; then, as many times,
// each pass's streams alone (its fields read and as many written, no arithmetic) on the fields
// the last step left. In a loop of their own, so that the passes' steps run as in a run (each
// pass finding in the caches what the one before it wrote), not with the scratch fields'
// traffic between them.
FluidTimes time_fluid(const BenchOptions& o) {
  fluid::Fluid fl = drop_in_channel(o);
  for (int s = 0; s < 2; ++s)
    fluid::step(fl);
  std::vector<double> t[3], ts[3];
  for (long s = 0; s < o.steps; ++s) {
    double seconds[3];
    time_passes(fl, seconds);
    for (int k = 0; k < 3; ++k)
      t[k].push_back(seconds[k]);
  }
  std::vector<fluid::Field> scratch(6, fluid::Field(fl.box.size()));
  const std::vector<Streams> st = pass_streams(fl, scratch);
  // The streams of pass k: st[first[k]] .. st[first[k + 1] - 1] (the derivatives' two).
  constexpr std::size_t first[4] = {0, 2, 3, 4};
  for (long s = 0; s < o.steps; ++s)
    for (std::size_t k = 0; k < 3; ++k) {
      double seconds = 0;
      for (std::size_t j = first[k]; j < first[k + 1]; ++j)
        seconds += perf::stream_fields(st[j].in, st[j].out, fl.box.size());
      ts[k].push_back(seconds);
    }
  FluidTimes r;
  for (std::size_t k = 0; k < 3; ++k)
    for (std::size_t j = first[k]; j < first[k + 1]; ++j) {
      r.read[k] += st[j].in.size();
      r.written[k] += st[j].out.size();
    }
  const double n = double(fl.box.nodes());
  const double bytes[3] = {kDerivativesBytes, kViscousBytes, kCollideBytes};
  const double flops[3] = {kDerivativesFlops, kViscousFlops, kCollideFlops};
  const char* names[3] = {"fluid: derivatives (Eqs. 13-16)", "fluid: viscous force",
                          "fluid: collide and stream (Eqs. 5-11)"};
  for (std::size_t k = 0; k < 3; ++k) {
    r.passes.push_back({names[k], perf::median(t[k]), n, n * bytes[k], n * flops[k]});
    // What the streams moved: their fields whole, the rows' padding too.
    const double moved = double(r.read[k] + r.written[k]) * double(fl.box.size()) * kValue;
    r.streams.push_back({names[k], perf::median(ts[k]), n, moved, 0});
  }
  return r;
}

Phase time_reference(const BenchOptions& o) {
  fluid::Fluid fl = drop_in_channel(o);
  fl.kernel = fluid::Kernel::reference;
  const long steps = std::max(2L, o.steps / 4);
  std::vector<double> t;
  for (long s = 0; s < steps; ++s) {
    const auto t0 = clock_type::now();
    fluid::step(fl);
    t.push_back(seconds_since(t0));
  }
  const double n = double(fl.box.nodes());
  return {"fluid step, reference kernel", perf::median(t), n,
          n * (kDerivativesBytes + kViscousBytes + kCollideBytes), 0.0};
}

// The paper's constricted circular pipe with one cell (cases/paper-constricted-circular.toml),
// every length scaled to the box: D = min(ny, nz) - 6.4 (49.6 in the paper's 105 x 56 x 56).
std::string pipe_case(const BenchOptions& o) {
  const double D = std::min(o.ny, o.nz) - 6.4, s = D / 49.6, sx = o.nx / 105.0;
  const auto num = [](double v) { return io::format_number(v); };
  return "[lattice]\nnx = " + std::to_string(o.nx) + "\nny = " + std::to_string(o.ny) +
         "\nnz = " + std::to_string(o.nz) +
         "\n[fluid]\nviscosity_outer = 3.93e-2\nviscosity_inner = 9.42e-3\n"
         "viscosity_membrane = 9.42e-3\npressure_drop = 5.5e-6\n"
         "[boundary]\ny = \"wall\"\nz = \"wall\"\n[pipe]\ndiameter = " +
         num(D) + "\n[pipe.constriction]\nstart = " + num(40.0 * sx) +
         "\nhalf_length = " + num(10.0 * sx) + "\nmin_diameter = " + num(19.2 * s) +
         "\n[[cell]]\ndiameter = " + num(22.0 * s) + "\ncenter = [" + num(10.5 * sx) + ", " +
         num(0.5 * (o.ny - 1)) + ", " + num(0.5 * (o.nz - 1)) +
         "]\nsubdivisions = 3\nstretch_modulus = 2.28e-5\nlocal_area_modulus = 2.28e-5\n"
         "global_area_modulus = 2.28e-5\nvolume_modulus = 2.28e-5\n";
}

struct PipeTimes {
  StepTimes t;
  fluid::WallForcing::Times walls;  // the medians of its parts
  double total = 0, nodes = 0, weights = 0, vertices = 0;
  long stencil_builds = 0;  // timed steps that built the cell's stencil (not updated it)
  double a_products = 0;   // the products' multiply-adds per component, all iterations
  double chunked_entries = 0;  // those, and the spread's entries
  double chunks = 0;           // the products' chunks of 4 (all iterations), and the spread's,
                               // an octet's entry counted as 204 / 132 of one
  fluid::WallLoads wall_loads;
  coupling::Membranes::Times cell_parts;  // the medians of the cell's parts
  coupling::CellWork cell_work;
  std::size_t cell_entries = 0, cell_nodes = 0;  // its stencil's (point, node) weights, nodes
  // The rows of A by how they are taken: in two stages, in octets of 8 rows and of 4, as rows.
  std::size_t rows_two_stage = 0, octets_of_8 = 0, octets_of_4 = 0, rows_general = 0;
  std::size_t spread_nodes = 0, node_octets = 0;  // the spread's nodes, and those in octets
  std::size_t stretch_nodes = 0, stretches = 0;   // those spread along x, and their stretches
  std::size_t points = 0, run_points = 0, runs = 0;  // wall points, those in runs along x, runs
};

PipeTimes time_pipe(const BenchOptions& o) {
  const io::Case c = io::parse_case(pipe_case(o), "bench");
  Simulation sim = make_simulation(c);
  for (int s = 0; s < 2; ++s)
    time_step(sim);
  PipeTimes r;
  const long builds_before = sim.membranes.stencil_builds;
  std::vector<double> fluid, walls, cells, total, wall_parts[3], cell_parts[5];
  for (long s = 0; s < o.steps; ++s) {
    StepTimes t;
    const auto t0 = clock_type::now();
    time_step(sim, &t);
    total.push_back(seconds_since(t0));
    fluid.push_back(t.fluid);
    walls.push_back(t.walls);
    cells.push_back(t.cells);
    const coupling::Membranes::Times& ct = sim.membranes.last_times;
    for (int k = 0; const double p : {ct.forces, ct.stencil, ct.spread, ct.interpolation, ct.move})
      cell_parts[k++].push_back(p);
    if (!sim.walls) continue;
    wall_parts[0].push_back(sim.walls->last_times.interpolation);
    wall_parts[1].push_back(sim.walls->last_times.iterations);
    wall_parts[2].push_back(sim.walls->last_times.correction);
  }
  r.stencil_builds = sim.membranes.stencil_builds - builds_before;
  r.total = perf::median(total);
  r.t = {perf::median(fluid), perf::median(walls), perf::median(cells)};
  r.cell_parts = {perf::median(cell_parts[0]), perf::median(cell_parts[1]),
                  perf::median(cell_parts[2]), perf::median(cell_parts[3]),
                  perf::median(cell_parts[4])};
  r.cell_work = coupling::cell_work(sim.membranes);
  r.cell_entries = sim.membranes.stencil.point_node.size();
  r.cell_nodes = sim.membranes.stencil.nodes.size();
  if (sim.walls) {
    r.walls = {perf::median(wall_parts[0]), perf::median(wall_parts[1]),
               perf::median(wall_parts[2])};
  }
  r.nodes = double(sim.fluid.box.nodes());
  r.weights = sim.walls ? double(sim.walls->stencil.point_weight.size()) : 0.0;
  if (sim.walls) {
    const fluid::WallForcing& w = *sim.walls;
    // The rows of A still read, and the two stages of the others (RingRows): 4 band values or
    // 4 points' terms count as a chunk (a weight vector or none, and G or H by component).
    // An entry of the rows taken 8 at a time (OctetRows) counts as 204 / 132 of a chunk: its
    // offset, its weight, and G by component for its 8 rows (4 + 8 + 3 x 64 bytes; the copies of
    // G into the groups not counted).
    const fluid::RingRows& rr = w.rings;
    const double two_stage = double(rr.products());
    const double octet_entries = double(w.octets.weight.size());
    r.a_products = (double(rr.a_entries) + two_stage + double(w.octets.products())) *
                   w.iterations;
    r.chunked_entries = r.a_products + double(w.spread.entries);
    // The spread likewise: the plain nodes' chunks, and the node octets' entries.
    constexpr double kOctetEntry = (4 + 8 + 3 * 64) / kWallBytesPerChunk;
    r.chunks = (double(rr.a_chunks) + two_stage / 4 + octet_entries * kOctetEntry) *
                   w.iterations +
               double(w.node_octets.plain_chunks) +
               double(w.node_octets.weight.size()) * kOctetEntry;
    r.wall_loads = fluid::wall_forcing_loads(w);
    r.rows_two_stage = rr.rows();
    for (const fluid::OctetRows::Octet& oc : w.octets.octets)
      ++(oc.half ? r.octets_of_4 : r.octets_of_8);
    r.rows_general = rr.general.size();
    r.spread_nodes = w.stencil.nodes.size();
    r.points = w.stencil.points;
    r.run_points = w.separable.run_index.size();
    r.runs = w.separable.runs.size();
    r.stretch_nodes = w.stretches.nodes();
    r.stretches = w.stretches.stretches.size();
    r.node_octets = w.node_octets.nodes();  // (a split box's shared points among them)
  }
  r.vertices = double(sim.membranes.cells.at(0).x.size());
  return r;
}

// Item 5's scaling: the fluid step's three passes (time_passes) on 1 thread and on `threads`
// in turn, each timed step after an untimed one (fluid::step) at its thread count, the order of
// the two alternating, so that each pair saw the same state of the machine: a VM's speed moves
// within minutes, and runs apart gave 1.07-2.41x for the same code (docs/performance.md, part 5
// (22), (23)). The pairs' ratios for the step and for each pass (a pass that scales less than
// the others showed where its threads lost their caches: part 5 (30)); none for 1 thread.
struct Scaling {
  std::vector<double> ratio;    // the step's, sorted
  std::vector<double> pass[3];  // derivatives, viscous force, collide; sorted
  double at(double q) const { return ratio[std::size_t(q * double(ratio.size() - 1) + 0.5)]; }
};
Scaling time_scaling(const BenchOptions& o, int threads) {
  Scaling r;
  if (threads < 2) return r;
  fluid::Fluid fl = drop_in_channel(o);
  for (long s = 0; s < o.steps; ++s) {
    double t[2][3];
    for (int i = 0; i < 2; ++i) {
      const int k = s % 2 == 0 ? i : 1 - i;  // 0: one thread
      omp_set_num_threads(k == 0 ? 1 : threads);
      fluid::step(fl);
      time_passes(fl, t[k]);
    }
    r.ratio.push_back((t[0][0] + t[0][1] + t[0][2]) / (t[1][0] + t[1][1] + t[1][2]));
    for (int p = 0; p < 3; ++p)
      r.pass[p].push_back(t[0][p] / t[1][p]);
  }
  omp_set_num_threads(threads);
  std::sort(r.ratio.begin(), r.ratio.end());
  for (std::vector<double>& p : r.pass)
    std::sort(p.begin(), p.end());
  return r;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

void run_bench(const BenchOptions& o, std::ostream& out) {
  const int threads = omp_get_max_threads();
  out << "rbcflow bench: " << o.nx << " x " << o.ny << " x " << o.nz << " nodes, " << o.steps
      << " steps per phase, " << threads << " thread" << (threads == 1 ? "" : "s")
      << (sizeof(lattice::real) == sizeof(double) ? ", double precision\n"
                                                  : ", fields in single precision\n");
  const Machine m{perf::measure_bandwidth(), perf::measure_fma_gflops(),
                  perf::measure_load_rate()};
  out << "machine: memory " << fixed(m.bandwidth.triad_gbs, 1) << " GB/s (triad), "
      << fixed(m.bandwidth.copy_gbs, 1) << " GB/s (copy); FMA peak " << fixed(m.fma_gflops, 1)
      << " GFLOP/s (" << perf::fma_vector_doubles() << " doubles per vector); loads from L1 "
      << fixed(m.loads_per_s / 1e9, 1) << " per ns\n";

  const FluidTimes fluid_times = time_fluid(o);
  std::vector<Phase> phases = fluid_times.passes;
  Phase fluid_total{"fluid step (sum of the three passes)", 0, phases[0].nodes, 0, 0};
  for (const Phase& p : phases) {
    fluid_total.seconds += p.seconds;
    fluid_total.bytes += p.bytes;
    fluid_total.flops += p.flops;
  }
  phases.push_back(fluid_total);
  const Phase reference = time_reference(o);
  phases.push_back(reference);
  const PipeTimes pipe = time_pipe(o);
  phases.push_back({"pipe + cell: fluid", pipe.t.fluid, pipe.nodes, fluid_total.bytes,
                    fluid_total.flops});
  const Phase walls{"pipe + cell: wall forcing (Eqs. 17-24)", pipe.t.walls, pipe.nodes,
                    pipe.weights * kWallBytesPerWeight + pipe.chunks * kWallBytesPerChunk,
                    pipe.weights * kWallFlopsPerWeight + pipe.chunked_entries * kWallFlopsPerEntry,
                    pipe.wall_loads.total()};
  phases.push_back(walls);
  // Its three parts, each bounded by its own loads (no MLUPS: parts of a phase).
  const Phase wall_parts[3] = {
      {"walls, part: interpolation of u* (Eq. 17)", pipe.walls.interpolation, 0, 0, 0,
       pipe.wall_loads.interpolation},
      {"walls, part: the products with A (Eqs. 21-24)", pipe.walls.iterations, 0, 0, 0,
       pipe.wall_loads.iterations},
      {"walls, part: spread and u = u* + G (Eq. 22)", pipe.walls.correction, 0, 0, 0,
       pipe.wall_loads.correction}};
  for (const Phase& p : wall_parts)
    phases.push_back(p);
  // The cell's parts (coupling::Membranes::Times), each bounded by its flops at the FMA peak or
  // its loads at the rate of loads (coupling::cell_work), of the threads it runs on: the forces
  // and the stencil one each, side by side (in turn on one thread), the spread and the
  // interpolation all (ibm::spread, ibm::interpolate), the move one. The phase's bound is theirs
  // in that order.
  const coupling::CellWork& cw = pipe.cell_work;
  const coupling::Membranes::Times& ct = pipe.cell_parts;
  const double one = 1.0 / threads;
  const auto part = [](const char* name, double seconds, const membrane::Work& w, double share) {
    Phase p{name, seconds, 0, 0, w.flops, w.loads};
    p.share = share;
    return p;
  };
  const Phase cell_parts[5] = {
      part("cell, part: membrane forces (Eq. 3; one thread)", ct.forces, cw.forces, one),
      part("cell, part: the stencil's weights (Eq. 18; one thread, beside the forces)", ct.stencil,
           cw.stencil, one),
      part("cell, part: spread of F to the nodes", ct.spread, cw.spread, 1),
      part("cell, part: interpolation of u and V + F at the vertices", ct.interpolation,
           cw.interpolation, 1),
      part("cell, part: moving the vertices (Eq. 25; one thread)", ct.move, cw.move, one)};
  double part_bound[5];
  for (int k = 0; k < 5; ++k)
    part_bound[k] = cell_parts[k].bound_seconds(m);
  Phase cell{"pipe + cell: cell (forces, spreading, interpolation)", pipe.t.cells, pipe.nodes, 0,
             0};
  cell.given_bound =
      (threads >= 2 ? std::max(part_bound[0], part_bound[1]) : part_bound[0] + part_bound[1]) +
      part_bound[2] + part_bound[3] + part_bound[4];
  phases.push_back(cell);
  for (const Phase& p : cell_parts)
    phases.push_back(p);
  phases.push_back({"pipe + cell: whole step", pipe.total, pipe.nodes, 0, 0});

  out << "\nms/step: the median over the steps of each phase\n"
         "\n| phase | ms/step | MLUPS | GB/s | GFLOP/s | bound ms | of bound |\n"
         "|---|---|---|---|---|---|---|\n";
  for (const Phase& p : phases) {
    const double b = p.bound_seconds(m);
    const int digits = p.seconds < 1e-4 ? 4 : 2;  // the cell's parts: tens of microseconds
    out << "| " << p.name << " | " << fixed(p.seconds * 1e3, digits) << " | "
        << (p.nodes > 0 ? fixed(p.mlups(), 1) : "-") << " | "
        << (p.bytes > 0 ? fixed(p.bytes / p.seconds / 1e9, 1) : "-") << " | "
        << (p.flops > 0 ? fixed(p.flops / p.seconds / 1e9, 1) : "-") << " | "
        << (b > 0 ? fixed(b * 1e3, digits) : "-") << " | "
        << (b > 0 ? fixed(100 * b / p.seconds, 0) + " %" : "-") << " |\n";
  }
  // Each pass against its own streams (perf::stream_fields): how near it runs to the time the
  // memory takes to move its fields as this layout holds them (separate arrays), whatever the
  // triad gives for 3 streams (docs/performance.md, "Where it stands").
  double streams_total = 0, streams_bytes = 0;
  std::size_t read = 0, written = 0;
  out << "\nstreams: each fluid pass's fields read and as many written, once, without its "
         "arithmetic, as many times right after the passes' steps (the memory's time for the "
         "pass's traffic)\n"
         "\n| pass | fields read, written | streams ms | GB/s | pass ms | streams / pass |\n"
         "|---|---|---|---|---|---|\n";
  for (int k = 0; k < 3; ++k) {
    const Phase& s = fluid_times.streams[std::size_t(k)];
    const Phase& p = phases[std::size_t(k)];
    streams_total += s.seconds;
    streams_bytes += s.bytes;
    read += fluid_times.read[k];
    written += fluid_times.written[k];
    out << "| " << p.name << " | " << fluid_times.read[k] << ", " << fluid_times.written[k] << " | "
        << fixed(s.seconds * 1e3, 2) << " | " << fixed(s.bytes / s.seconds / 1e9, 1) << " | "
        << fixed(p.seconds * 1e3, 2) << " | " << fixed(100 * s.seconds / p.seconds, 0) << " % |\n";
  }
  out << "| " << fluid_total.name << " | " << read << ", " << written << " | "
      << fixed(streams_total * 1e3, 2) << " | " << fixed(streams_bytes / streams_total / 1e9, 1)
      << " | " << fixed(fluid_total.seconds * 1e3, 2) << " | "
      << fixed(100 * streams_total / fluid_total.seconds, 0) << " % |\n";

  out << "\npipe + cell: D = " << fixed(std::min(o.ny, o.nz) - 6.4, 1) << ", "
      << std::size_t(pipe.weights) << " wall weights (" << pipe.run_points << " of the "
      << pipe.points << " points interpolated in " << pipe.runs << " runs along x), "
      << std::size_t(pipe.a_products) << " multiply-adds a component in the products with A (its "
      << "rows: " << pipe.rows_two_stage << " in two stages, " << pipe.octets_of_8
      << " octets of 8 and " << pipe.octets_of_4 << " of 4 by the section's symmetries, "
      << pipe.rows_general << " read as rows), the spread onto " << pipe.spread_nodes << " nodes ("
      << pipe.stretch_nodes << " of them in " << pipe.stretches << " stretches along x, "
      << pipe.node_octets << " 8 or 4 at a time by the same symmetries), "
      << std::size_t(pipe.vertices) << " vertices; the whole step runs at "
      << fixed(100 * pipe.t.fluid / pipe.total, 0)
      << " % of its own fluid part's rate, and would at "
      << fixed(100 * pipe.t.fluid / (pipe.total - pipe.t.walls + walls.bound_seconds(m)), 0)
      << " % with the wall forcing at its bound; at "
      << fixed(100 * fluid_total.seconds / pipe.total, 0)
      << " % of the fluid-only rate (the box's fluid step without walls, whose dead nodes the "
      << "pipe skips); the cell's "
      << "stencil built in " << pipe.stencil_builds << " of " << o.steps
      << " steps (its weights updated in the others)\n";
  out << "walls: counted a step: " << std::size_t(walls.flops) << " flops, "
      << std::size_t(walls.bytes) << " bytes through the caches (an upper bound) and "
      << std::size_t(walls.loads) << " loads (interpolation "
      << std::size_t(pipe.wall_loads.interpolation) << ", products with A "
      << std::size_t(pipe.wall_loads.iterations) << ", spread "
      << std::size_t(pipe.wall_loads.correction) << ")\n";
  out << "cell: " << std::size_t(pipe.vertices) << " vertices, " << pipe.cell_entries
      << " weights onto " << pipe.cell_nodes << " nodes; counted a step (flops, loads):";
  const char* short_names[5] = {"membrane forces", "stencil's weights", "spread of F",
                                "interpolation", "move"};
  for (int k = 0; k < 5; ++k) {
    out << (k ? ", " : " ") << short_names[k] << " " << std::size_t(cell_parts[k].flops) << " and "
        << std::size_t(cell_parts[k].loads);
  }
  out << "\n";

  const Scaling scaling = time_scaling(o, threads);
  if (!scaling.ratio.empty()) {
    out << "\nthreads: the fluid step on 1 and " << threads << " threads in turn, "
        << scaling.ratio.size() << " pairs: " << fixed(perf::median(scaling.ratio), 2)
        << "x as fast on " << threads << " (the pairs' median; quartiles "
        << fixed(scaling.at(0.25), 2) << "-" << fixed(scaling.at(0.75), 2)
        << "); its passes (medians): derivatives " << fixed(perf::median(scaling.pass[0]), 2)
        << "x, viscous force " << fixed(perf::median(scaling.pass[1]), 2)
        << "x, collide and stream " << fixed(perf::median(scaling.pass[2]), 2) << "x\n";
  }

  nlohmann::json j;
  j["size"] = {o.nx, o.ny, o.nz};
  j["threads"] = threads;
  j["precision"] = sizeof(lattice::real) == sizeof(double) ? "double" : "single";
  j["steps"] = o.steps;
  j["statistic"] = "median of the steps";
  j["mlups_fluid"] = fluid_total.mlups();
  j["mlups_fluid_reference"] = reference.mlups();
  j["mlups_total"] = 1e-6 * pipe.nodes / pipe.total;
  j["mlups_pipe_fluid"] = 1e-6 * pipe.nodes / pipe.t.fluid;
  j["cell_stencil_builds"] = pipe.stencil_builds;
  j["ms_derivatives"] = 1e3 * phases[0].seconds;
  j["ms_viscous"] = 1e3 * phases[1].seconds;
  j["ms_collide"] = 1e3 * phases[2].seconds;
  j["ms_walls"] = 1e3 * pipe.t.walls;
  j["ms_walls_interpolation"] = 1e3 * pipe.walls.interpolation;
  j["ms_walls_iterations"] = 1e3 * pipe.walls.iterations;
  j["ms_walls_correction"] = 1e3 * pipe.walls.correction;
  j["ms_cells"] = 1e3 * pipe.t.cells;
  j["ms_cell_forces"] = 1e3 * ct.forces;
  j["ms_cell_stencil"] = 1e3 * ct.stencil;
  j["ms_cell_spread"] = 1e3 * ct.spread;
  j["ms_cell_interpolation"] = 1e3 * ct.interpolation;
  j["ms_cell_move"] = 1e3 * ct.move;
  j["fraction_of_bound_cells"] = cell.bound_seconds(m) / cell.seconds;
  j["fraction_of_bound_membrane"] = part_bound[0] / ct.forces;
  j["fraction_of_bound_fluid"] = fluid_total.bound_seconds(m) / fluid_total.seconds;
  j["ms_streams_derivatives"] = 1e3 * fluid_times.streams[0].seconds;
  j["ms_streams_viscous"] = 1e3 * fluid_times.streams[1].seconds;
  j["ms_streams_collide"] = 1e3 * fluid_times.streams[2].seconds;
  j["fraction_of_streams_fluid"] = streams_total / fluid_total.seconds;
  j["triad_gbs"] = m.bandwidth.triad_gbs;
  j["fma_gflops"] = m.fma_gflops;
  j["loads_per_ns"] = m.loads_per_s / 1e9;
  j["fraction_of_bound_walls"] = walls.bound_seconds(m) / walls.seconds;
  if (!scaling.ratio.empty()) {
    j["speedup_fluid_threads"] = perf::median(scaling.ratio);
    j["speedup_threads_derivatives"] = perf::median(scaling.pass[0]);
    j["speedup_threads_viscous"] = perf::median(scaling.pass[1]);
    j["speedup_threads_collide"] = perf::median(scaling.pass[2]);
  }
  out << j.dump() << "\n";
}

}  // namespace app
