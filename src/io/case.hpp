#pragma once
// The case file (docs: ../shared/docs/interface.md): parsing, complete validation, defaults,
// `--set KEY=VALUE` overrides and the case as run (case.toml).
#include <array>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "geometry/pipe.hpp"
#include "membrane/shape.hpp"

namespace io {

// Thrown for every bad input; the message is the one line shown to the user (exit code 2).
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class BoxFace { wall, periodic };
// How phi starts when there is no cell: all outer fluid, all inner fluid, or two layers with
// the inner fluid (phi_max) below the middle plane of y or z and a tanh profile across it.
enum class InitialPhase { outer, inner, two_layer_y, two_layer_z };

struct LatticeSection {
  int nx = 16;
  int ny = 24;
  int nz = 4;

  bool operator==(const LatticeSection&) const = default;
};

struct FluidSection {
  double viscosity_outer = 3.93e-2;     // mu_A, plasma (phi = phi_min)
  double viscosity_inner = 9.42e-3;     // mu_B, cytoplasm (phi = phi_max)
  double viscosity_membrane = 9.42e-3;  // mu_M
  double pressure_drop = 1.0e-4;        // inlet minus outlet across the periodic x boundary
  std::array<double, 3> body_force = {0.0, 0.0, 0.0};

  bool operator==(const FluidSection&) const = default;
};

struct PhaseFieldSection {
  double a = 1.0;
  double b = 6.7;
  double temperature = 3.5e-2;
  double kappa = 0.5;
  InitialPhase initial = InitialPhase::outer;

  bool operator==(const PhaseFieldSection&) const = default;
};

struct BoundarySection {
  BoxFace y = BoxFace::wall;
  BoxFace z = BoxFace::periodic;

  bool operator==(const BoundarySection&) const = default;
};

struct RunSection {
  long steps = 30000;
  long output_every = 500;
  long snapshot_every = 10000;  // 0: no snapshots
  long checkpoint_every = 0;    // 0: only at the end and on interruption
  int threads = 0;              // 0: all cores

  bool operator==(const RunSection&) const = default;
};

struct OutputSection {
  std::string directory = "out/default";
  bool profiles = true;

  bool operator==(const OutputSection&) const = default;
};

struct ConstrictionSection {
  double start = 0;         // Lp
  double half_length = 0;   // Ls
  double min_diameter = 0;  // Dmin, or Ld of a square pipe
  bool operator==(const ConstrictionSection&) const = default;
};

// A pipe along x whose wall is an immersed boundary (model.md §4). Exactly one of
// points_per_ring (> 0) and point_spacing is in use; without either, point_spacing = 1.
struct PipeSection {
  geometry::PipeShape shape = geometry::PipeShape::circular;
  double diameter = 0;                // Dmax, or the side Ly of a square pipe
  std::array<double, 2> center = {};  // (y, z) of the axis; default: the box centre
  int points_per_ring = 0;
  double point_spacing = 1.0;
  int forcing_iterations = 6;
  // Off (the paper's method): p is not corrected. On: the flux of u is the same through every
  // section (fluid::WallForcing::correct_pressure with FluidParams::exact_pressure_moment).
  bool flux_correction = false;
  std::optional<ConstrictionSection> constriction;
  bool operator==(const PipeSection&) const = default;
};

// One red blood cell (model.md §5): a mesh of 4^n triangles per octahedron face shaped as a
// biconcave disk (thin axis along `axis`) or a sphere of diameter D0, and the moduli of Eq. 2.
struct CellSection {
  membrane::Shape shape = membrane::Shape::biconcave;
  double diameter = 22.0;             // D0
  std::array<double, 3> center = {};  // required
  int subdivisions = 3;               // 258 vertices
  std::array<double, 3> axis = {1.0, 0.0, 0.0};
  double stretch_modulus = 2.28e-5;      // mean K^l
  double local_area_modulus = 2.28e-5;   // K^a
  double global_area_modulus = 2.28e-5;  // K^A
  double volume_modulus = 2.28e-5;       // K^V
  double bending_modulus = 0.0;          // beyond the paper (which neglects bending)
  bool operator==(const CellSection&) const = default;
};

// How the vertices move (Eq. 25, X(t+1) = X(t) + U_j): with the fluid velocity half-way through
// the step, u(t) + (V + F)/2 (time_centred, the default), or with u(t) itself (eq25, the paper's
// literal form, whose cells inflate over long runs: docs/validation.md, "Cells").
enum class VertexVelocity { time_centred, streamed, eq25 };
struct CouplingSection {
  VertexVelocity vertex_velocity = VertexVelocity::time_centred;
  // Beyond the paper: the vertex velocities less the uniform normal part that would change a
  // cell's volume, so that every move returns it to its reference volume (coupling::conserve_volume).
  bool volume_correction = false;
  bool operator==(const CouplingSection&) const = default;
};

// Similarity scaling (model.md §7): the drive (pressure drop and body force) and the moduli are
// multiplied by `factor`, so the flow is `factor` times faster at the same capillary number
// Ca = mu_A U D0^2 / K; Re grows by the same factor. Applied when the run is set up, never
// silently: the case keeps the unscaled values and the factor, and the run prints both.
struct SimilaritySection {
  double factor = 1.0;
  bool operator==(const SimilaritySection&) const = default;
};

// Physical units (model.md §6), optional: the first cell's diameter, the plasma's viscosity and
// density. The lattice spacing is D~0 / D0 and the time step mu_A dx~^2 / nu~ (nu~ = mu~ / rho~),
// so that the outer fluid has the plasma's kinematic viscosity; every output then also comes in
// micrometres, milliseconds and millimetres per second (app::PhysicalScale).
struct UnitsSection {
  double cell_diameter_um = 0;       // D~0, um
  double plasma_viscosity_pa_s = 0;  // mu~ of the outer fluid, Pa s
  double density_kg_m3 = 0;          // rho~, kg/m^3
  bool operator==(const UnitsSection&) const = default;
};

struct Case {
  LatticeSection lattice;
  FluidSection fluid;
  PhaseFieldSection phase_field;
  BoundarySection boundary;
  std::optional<PipeSection> pipe;
  std::vector<CellSection> cells;
  CouplingSection coupling;
  SimilaritySection similarity;
  std::optional<UnitsSection> units;
  RunSection run;
  OutputSection output;

  bool operator==(const Case&) const = default;
};

// The built-in default case: a small pressure-driven channel of plasma (walls in y, periodic z)
// that reaches steady plane Poiseuille flow in about 30000 steps (seconds).
Case default_case();

// Parses TOML text (name is used in messages), applies the overrides ("dotted.key=value", the
// value read as TOML, or as a plain string when it is not valid TOML), and validates everything.
// Throws InputError with one line naming the key, the value and what is allowed.
Case parse_case(std::string_view toml_text, std::string_view name,
                const std::vector<std::string>& overrides = {});
Case load_case(const std::string& path, const std::vector<std::string>& overrides = {});
// The default case with overrides applied and validated.
Case default_case_with(const std::vector<std::string>& overrides);

// What `rbcflow run` runs without a case file: the paper's constricted circular pipe with one
// cell (Section 4.2) at half the resolution, with the paper's dimensionless groups (D0/D, Dmin/D0,
// Ls/D0, viscosity ratio, capillary number) and an explicit similarity factor, so that the cell
// passes the constriction in minutes. builtin_case_text() is its TOML, with the reasoning.
std::string_view builtin_case_text();
Case builtin_case_with(const std::vector<std::string>& overrides);

// Checks the whole case (ranges and cross-field conditions), throws InputError; its message
// names the key, the value and what is allowed, without parse_case's "case NAME: " prefix.
void validate(const Case& c);

// The case as run, every default filled in, as TOML text that parse_case reads back unchanged.
std::string to_toml(const Case& c);

std::string_view to_string(BoxFace f);
std::string_view to_string(VertexVelocity v);
std::string_view to_string(geometry::PipeShape s);
// The viscosity of the fluid that fills the box at the start (phase_field.initial): the outer
// one, the inner one, or the smaller of the two layers'. A cell's inside does not count: the
// long sound waves that the flux correction's bulk viscosity is set against live around it.
double filling_viscosity(const Case& c);
// The case with the similarity factor applied (factor 1 afterwards): what the solver runs.
Case scaled(const Case& c);
// The vertices of a cell of the case at its start (membrane::make_shape).
std::vector<membrane::Vec3> initial_vertices(const CellSection& cell);
// The clearance a cell's vertices need from the pipe's wall points and the box walls.
inline constexpr double cell_clearance = 2.0;

// The pipe of a case in the geometry library's terms (the box length is its period).
geometry::Pipe make_pipe(const Case& c);
// The largest point spacing along the wall that keeps it tight (model.md §4: leaks beyond).
inline constexpr double max_point_spacing = 1.5;
// The reach of the Peskin kernel: a pipe needs this much room to the box faces.
inline constexpr double kernel_reach = 2.0;
std::string_view to_string(InitialPhase p);

}  // namespace io
