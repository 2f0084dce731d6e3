#include "app/mesh_command.hpp"

#include <CLI/CLI.hpp>
#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <ostream>
#include <sstream>

#include "app/cli.hpp"
#include "io/files.hpp"
#include "io/vtp.hpp"
#include "membrane/mesh.hpp"
#include "membrane/shape.hpp"

namespace app {

namespace {

template <typename T>
std::string text(const T& value) {
  std::ostringstream s;
  s << value;
  return s.str();
}

std::vector<std::array<double, 3>> as_arrays(const std::vector<membrane::Vec3>& v) {
  std::vector<std::array<double, 3>> a;
  a.reserve(v.size());
  for (const membrane::Vec3& p : v)
    a.push_back({p.x, p.y, p.z});
  return a;
}

// The first thing wrong with the options, as the line to show; nothing if they are valid.
std::optional<std::string> invalid(const MeshOptions& o) {
  if (!membrane::parse_shape(o.shape))
    return "--shape '" + o.shape + "' is not allowed: use sphere or biconcave";
  if (!(o.diameter > 0) || !std::isfinite(o.diameter))
    return "--diameter " + text(o.diameter) + " is not allowed: it must be a positive number";
  if (o.subdivisions < 0 || o.subdivisions > membrane::max_subdivisions) {
    return "--subdivisions " + text(o.subdivisions) + " is not allowed: use 0 to " +
           text(membrane::max_subdivisions);
  }
  const bool finite_axis =
      std::all_of(o.axis.begin(), o.axis.end(), [](double v) { return std::isfinite(v); });
  if (o.axis.size() != 3 || !finite_axis || (o.axis[0] == 0 && o.axis[1] == 0 && o.axis[2] == 0)) {
    std::string given;
    for (double v : o.axis)
      given += (given.empty() ? "" : ",") + text(v);
    return "--axis '" + given + "' is not allowed: use three numbers X,Y,Z, not all zero";
  }
  if (!o.out.empty()) {
    const std::filesystem::path p(o.out);
    if (p.extension() != ".vtp")
      return "--out '" + o.out + "' is not allowed: the file name must end in .vtp";
    const std::filesystem::path dir = p.parent_path().empty() ? "." : p.parent_path();
    if (!std::filesystem::is_directory(dir))
      return "--out '" + o.out + "' is not allowed: the folder '" + dir.string() +
             "' does not exist";
  }
  return std::nullopt;
}

}  // namespace

CLI::App* add_mesh_command(CLI::App& cli, MeshOptions& o) {
  CLI::App* cmd = cli.add_subcommand("mesh", "build a membrane mesh and print its measures (JSON)");
  cmd->add_option("--shape", o.shape, "sphere or biconcave")->required();
  cmd->add_option("--diameter", o.diameter, "cell diameter D0 (lattice units), > 0")->required();
  cmd->add_option("--subdivisions", o.subdivisions,
                  "4^n triangles per octahedron face, n = 0..6 (3 gives 258 vertices)")
      ->required();
  cmd->add_option("--axis", o.axis, "the biconcave disk's thin axis (default 1,0,0)")
      ->delimiter(',')
      ->type_name("X,Y,Z");
  cmd->add_option("--out", o.out, "also write the mesh as a VTK PolyData file")
      ->type_name("FILE.vtp");
  return cmd;
}

int run_mesh_command(const MeshOptions& o, std::ostream& out, std::ostream& err,
                     bool writes_files) {
  if (const auto why = invalid(o)) {
    err << "rbcflow: " << *why << "\n";
    return exit_bad_input;
  }
  const membrane::Shape shape = *membrane::parse_shape(o.shape);
  const membrane::Mesh mesh = membrane::octahedron_sphere(o.subdivisions);
  const membrane::Vec3 axis{o.axis[0], o.axis[1], o.axis[2]};
  const std::vector<membrane::Vec3> x = membrane::make_shape(mesh, shape, o.diameter, {}, axis);
  const double volume = membrane::volume(mesh, x);
  const double area = membrane::area(mesh, x);

  if (!o.out.empty() && writes_files) {
    try {
      io::write_file_atomic(
          o.out, io::poly_data_vtp(as_arrays(x), mesh.triangles,
                                   {{"normal", as_arrays(membrane::vertex_normals(mesh, x))}}));
    } catch (const io::OutputError& e) {
      err << "rbcflow: --out '" << o.out << "' is not writable: " << e.what() << "\n";
      return exit_bad_input;
    }
  }

  nlohmann::ordered_json j;
  j["shape"] = membrane::to_string(shape);
  j["diameter"] = o.diameter;
  j["subdivisions"] = o.subdivisions;
  if (shape == membrane::Shape::biconcave) j["axis"] = o.axis;
  j["vertices"] = mesh.vertex_count();
  j["triangles"] = mesh.triangles.size();
  j["edges"] = mesh.edges.size();
  j["volume"] = volume;
  j["area"] = area;
  j["reduced_volume"] = membrane::reduced_volume(volume, area);
  out << j.dump() << "\n";
  return exit_ok;
}

}  // namespace app
