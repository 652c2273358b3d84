#include "study/io/vtp_output.hpp"

#include <bit>
#include <cstring>
#include <stdexcept>
#include <type_traits>

#include "study/io/output.hpp"

namespace shearlab {

std::size_t VtpArray::size() const {
    return std::visit([](const auto& v) { return v.size(); }, values);
}

namespace {

template <class T>
const char* vtk_type_name() {
    if constexpr (std::is_same_v<T, double>) return "Float64";
    else if constexpr (std::is_same_v<T, std::int64_t>) return "Int64";
    else if constexpr (std::is_same_v<T, std::int32_t>) return "Int32";
    else return "UInt8";
}

// Appends the bytes of v little-endian, whatever the host's byte order.
template <class T>
void append_le(std::string& out, const T* v, std::size_t n) {
    const std::size_t bytes = n * sizeof(T);
    const std::size_t at = out.size();
    out.resize(at + bytes);
    if (bytes) std::memcpy(out.data() + at, v, bytes);
    if constexpr (std::endian::native == std::endian::big && sizeof(T) > 1) {
        for (std::size_t k = 0; k < n; ++k) {
            char* b = out.data() + at + k * sizeof(T);
            for (std::size_t lo = 0, hi = sizeof(T) - 1; lo < hi; ++lo, --hi) std::swap(b[lo], b[hi]);
        }
    }
}

// The appended block and the header lines that point into it.
struct Appender {
    std::string block;
    template <class T>
    void data_array(std::string& xml, const std::string& name, int components, const std::vector<T>& v,
                    const char* indent) {
        xml += indent;
        xml += "<DataArray type=\"";
        xml += vtk_type_name<T>();
        xml += "\" Name=\"";
        xml += name;
        xml += "\" NumberOfComponents=\"";
        xml += std::to_string(components);
        xml += "\" format=\"appended\" offset=\"";
        xml += std::to_string(block.size());
        xml += "\"/>\n";
        const std::uint64_t bytes = v.size() * sizeof(T);
        append_le(block, &bytes, 1);
        append_le(block, v.data(), v.size());
    }
};

void check_array(const std::string& path, const VtpArray& a, std::size_t tuples, const char* where) {
    if (a.components < 1 || a.size() != tuples * static_cast<std::size_t>(a.components))
        throw std::invalid_argument(path + ": " + where + " array '" + a.name + "' has " + std::to_string(a.size()) +
                                    " values, expected " + std::to_string(tuples) + " x " +
                                    std::to_string(a.components));
}

std::vector<std::size_t> active(const Particles& p) {
    std::vector<std::size_t> idx;
    idx.reserve(p.size());
    for (std::size_t i = 0; i < p.size(); ++i)
        if (p.active[i]) idx.push_back(i);
    return idx;
}

void push(std::vector<double>& out, const Vec3& v) {
    out.push_back(v.x());
    out.push_back(v.y());
    out.push_back(v.z());
}

}  // namespace

PolyFrame particle_frame(const Particles& p, double time) {
    const auto idx = active(p);
    PolyFrame f;
    f.cells = PolyFrame::Cells::vertices;
    f.cell_count = idx.size();
    f.field_data.emplace_back("TIME", time);
    f.points.reserve(3 * idx.size());
    std::vector<std::int64_t> id;
    std::vector<std::int32_t> material;
    std::vector<double> radius, v, w, force;
    id.reserve(idx.size());
    material.reserve(idx.size());
    radius.reserve(idx.size());
    v.reserve(3 * idx.size());
    w.reserve(3 * idx.size());
    force.reserve(3 * idx.size());
    for (std::size_t i : idx) {
        push(f.points, p.x[i]);
        id.push_back(static_cast<std::int64_t>(p.id[i]));
        material.push_back(static_cast<std::int32_t>(p.material[i]));
        radius.push_back(p.radius[i]);
        push(v, p.v[i]);
        push(w, p.omega[i]);
        push(force, p.f[i]);
    }
    f.point_data.push_back({"id", 1, std::move(id)});
    f.point_data.push_back({"material", 1, std::move(material)});
    f.point_data.push_back({"radius", 1, std::move(radius)});
    f.point_data.push_back({"velocity", 3, std::move(v)});
    f.point_data.push_back({"angular_velocity", 3, std::move(w)});
    f.point_data.push_back({"force", 3, std::move(force)});
    return f;
}

PolyFrame bond_frame(const Particles& p, const Domain& d, const BondModel& m, double time) {
    const BondList& b = m.bonds();
    const std::size_t n = b.size();
    PolyFrame f;
    f.cells = PolyFrame::Cells::lines;
    f.cell_count = n;
    f.field_data.emplace_back("TIME", time);
    f.points.reserve(6 * n);
    std::vector<std::int64_t> id(n);
    std::vector<std::uint8_t> intact(n), mode(n);
    std::vector<double> fn(n), ft(n), mn(n), mt(n), sig(n), tau(n), rb(n);
    for (std::size_t k = 0; k < n; ++k) {
        const Vec3& xi = p.x[static_cast<std::size_t>(b.i[k])];
        Vec3 dx = xi - p.x[static_cast<std::size_t>(b.j[k])];
        if (d.any_periodic()) dx = d.min_image(dx);
        push(f.points, xi);
        push(f.points, xi - dx);
        id[k] = static_cast<std::int64_t>(k);
        intact[k] = b.intact[k] ? 1 : 0;
        mode[k] = b.intact[k] ? 0 : b.mode[k];
        rb[k] = b.section[k].radius;
        const BondState& s = b.state[k];  // zero for a broken bond (BondModel::apply_breaks)
        const BondStress st = bond_stress(s, b.section[k]);
        fn[k] = s.fn;
        ft[k] = s.ft.norm();
        mn[k] = s.mn;
        mt[k] = s.mt.norm();
        sig[k] = st.tensile;
        tau[k] = st.shear;
    }
    f.cell_data.push_back({"bond_id", 1, std::move(id)});
    f.cell_data.push_back({"intact", 1, std::move(intact)});
    f.cell_data.push_back({"break_mode", 1, std::move(mode)});
    f.cell_data.push_back({"normal_force_N", 1, std::move(fn)});
    f.cell_data.push_back({"shear_force_N", 1, std::move(ft)});
    f.cell_data.push_back({"twisting_moment_N_m", 1, std::move(mn)});
    f.cell_data.push_back({"bending_moment_N_m", 1, std::move(mt)});
    f.cell_data.push_back({"tensile_stress_Pa", 1, std::move(sig)});
    f.cell_data.push_back({"shear_stress_Pa", 1, std::move(tau)});
    f.cell_data.push_back({"bond_radius_m", 1, std::move(rb)});
    return f;
}

std::size_t write_vtp(const std::string& path, const PolyFrame& f) {
    const std::size_t np = f.point_count();
    if (f.points.size() != 3 * np) throw std::invalid_argument(path + ": the point coordinates are not triples");
    const bool lines = f.cells == PolyFrame::Cells::lines;
    if ((lines && np != 2 * f.cell_count) || (!lines && np != f.cell_count))
        throw std::invalid_argument(path + ": " + std::to_string(f.cell_count) + " cells do not match " +
                                    std::to_string(np) + " points");
    for (const VtpArray& a : f.point_data) check_array(path, a, np, "point");
    for (const VtpArray& a : f.cell_data) check_array(path, a, f.cell_count, "cell");

    std::string xml;
    xml.reserve(4096);
    xml += "<?xml version=\"1.0\"?>\n"
           "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n"
           "  <PolyData>\n";
    if (!f.field_data.empty()) {
        xml += "    <FieldData>\n";
        for (const auto& [name, value] : f.field_data) {
            xml += "      <DataArray type=\"Float64\" Name=\"";
            xml += name;
            xml += "\" NumberOfTuples=\"1\" format=\"ascii\">";
            append_number(xml, value);
            xml += "</DataArray>\n";
        }
        xml += "    </FieldData>\n";
    }
    const std::string nc = std::to_string(f.cell_count);
    xml += "    <Piece NumberOfPoints=\"";
    xml += std::to_string(np);
    xml += "\" NumberOfVerts=\"";
    xml += lines ? "0" : nc;
    xml += "\" NumberOfLines=\"";
    xml += lines ? nc : "0";
    xml += "\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
    Appender app;
    app.block.reserve(f.points.size() * 8 + (f.point_data.size() + f.cell_data.size() + 3) * 16 +
                      (np + f.cell_count) * 96);
    auto arrays = [&](const char* tag, const std::vector<VtpArray>& list) {
        xml += "      <";
        xml += tag;
        xml += ">\n";
        for (const VtpArray& a : list)
            std::visit([&](const auto& v) { app.data_array(xml, a.name, a.components, v, "        "); }, a.values);
        xml += "      </";
        xml += tag;
        xml += ">\n";
    };
    arrays("PointData", f.point_data);
    arrays("CellData", f.cell_data);
    xml += "      <Points>\n";
    app.data_array(xml, "Points", 3, f.points, "        ");
    xml += "      </Points>\n";
    // connectivity and offsets (the end of each cell in connectivity)
    const std::size_t per = lines ? 2 : 1;
    std::vector<std::int64_t> conn(np), off(f.cell_count);
    for (std::size_t k = 0; k < np; ++k) conn[k] = static_cast<std::int64_t>(k);
    for (std::size_t c = 0; c < f.cell_count; ++c) off[c] = static_cast<std::int64_t>((c + 1) * per);
    xml += lines ? "      <Lines>\n" : "      <Verts>\n";
    app.data_array(xml, "connectivity", 1, conn, "        ");
    app.data_array(xml, "offsets", 1, off, "        ");
    xml += lines ? "      </Lines>\n" : "      </Verts>\n";
    xml += "    </Piece>\n  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _";

    AtomicFile out(path);
    out.stream().write(xml.data(), static_cast<std::streamsize>(xml.size()));
    out.stream().write(app.block.data(), static_cast<std::streamsize>(app.block.size()));
    static constexpr char tail[] = "\n  </AppendedData>\n</VTKFile>\n";
    out.stream().write(tail, sizeof tail - 1);
    out.commit();
    return xml.size() + app.block.size() + sizeof tail - 1;
}

void VtkCollection::add(double timestep, const std::string& file) {
    entries_.emplace_back(timestep, file);
    std::string s =
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n"
        "  <Collection>\n";
    for (const auto& [t, name] : entries_) {
        s += "    <DataSet timestep=\"";
        append_number(s, t);
        s += "\" group=\"\" part=\"0\" file=\"";
        s += name;
        s += "\"/>\n";
    }
    s += "  </Collection>\n</VTKFile>\n";
    write_text_atomic(path_, s);
}

}  // namespace shearlab
