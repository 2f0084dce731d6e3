#include "io/vtk.hpp"

#include <cstdint>
#include <cstring>
#include <sstream>

#include "io/csv.hpp"

namespace io {

std::string image_data_vti(const fluid::Box& box, const fluid::Fields& f,
                           std::span<const std::size_t> membrane_nodes) {
  // The nodes in the order (x, y, z), without the rows' padding (fluid::Box).
  const std::size_t n = box.nodes();
  const std::vector<double> ux = fluid::nodes_of(box, f.ux), uy = fluid::nodes_of(box, f.uy),
                            uz = fluid::nodes_of(box, f.uz);
  std::vector<double> u(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    u[3 * i] = ux[i];
    u[3 * i + 1] = uy[i];
    u[3 * i + 2] = uz[i];
  }
  std::string data;
  std::ostringstream arrays;
  auto array = [&](const char* name, int components, std::span<const double> values) {
    arrays << "        <DataArray type=\"Float64\" Name=\"" << name << "\" NumberOfComponents=\""
           << components << "\" format=\"appended\" offset=\"" << data.size() << "\"/>\n";
    append_block(data, values);
  };
  array("phi", 1, fluid::nodes_of(box, f.phi));  // Float64 in any build
  array("p", 1, fluid::nodes_of(box, f.p));
  array("u", 3, u);
  if (!membrane_nodes.empty()) {
    std::vector<double> flag(box.size(), 0.0);
    for (std::size_t m : membrane_nodes)
      flag[m] = 1.0;
    array("membrane", 1, fluid::nodes_of(box, flag));
  }
  std::ostringstream s;
  const std::string extent = "0 " + std::to_string(box.nx - 1) + " 0 " +
                             std::to_string(box.ny - 1) + " 0 " + std::to_string(box.nz - 1);
  s << "<?xml version=\"1.0\"?>\n"
    << "<VTKFile type=\"ImageData\" version=\"1.0\" byte_order=\"LittleEndian\" "
       "header_type=\"UInt64\">\n"
    << "  <ImageData WholeExtent=\"" << extent << "\" Origin=\"0 0 0\" Spacing=\"1 1 1\">\n"
    << "    <Piece Extent=\"" << extent << "\">\n"
    << "      <PointData Scalars=\"phi\" Vectors=\"u\">\n"
    << arrays.str() << "      </PointData>\n"
    << "    </Piece>\n"
    << "  </ImageData>\n"
    << "  <AppendedData encoding=\"raw\">\n   _";
  std::string out = s.str();
  out += data;
  out += "\n  </AppendedData>\n</VTKFile>\n";
  return out;
}

std::string collection_pvd(const std::vector<SeriesEntry>& entries) {
  std::string s =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\" "
      "byte_order=\"LittleEndian\">\n  <Collection>\n";
  for (const SeriesEntry& e : entries) {
    s += "    <DataSet timestep=\"" + format_number(e.time) + "\" group=\"\" part=\"" +
         std::to_string(e.part) + "\" file=\"" + e.file + "\"/>\n";
  }
  s += "  </Collection>\n</VTKFile>\n";
  return s;
}

}  // namespace io
