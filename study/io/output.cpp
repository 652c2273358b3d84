#include "study/io/output.hpp"

#include <atomic>
#include <cctype>
#include <charconv>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <random>
#include <stdexcept>
#include <system_error>

#include <unistd.h>

namespace shearlab {

namespace {

// This host's name with anything but [A-Za-z0-9-] replaced by '_', at most 32
// characters ("host" when it cannot be read).
std::string host_tag() {
    char buf[256] = {};
    std::string h = ::gethostname(buf, sizeof buf - 1) == 0 ? std::string(buf) : std::string();
    if (h.empty()) h = "host";
    if (h.size() > 32) h.resize(32);
    for (char& ch : h)
        if (!std::isalnum(static_cast<unsigned char>(ch)) && ch != '-') ch = '_';
    return h;
}

// 64 random bits drawn once per process, as 16 hex digits.
std::string random_tag() {
    std::uint64_t r = 0;
    try {
        std::random_device rd;
        r = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
    } catch (const std::exception&) {
        // no entropy source: the clock still differs between processes
    }
    r ^= static_cast<std::uint64_t>(std::chrono::steady_clock::now().time_since_epoch().count());
    char hex[17];
    std::snprintf(hex, sizeof hex, "%016llx", static_cast<unsigned long long>(r));
    return hex;
}

}  // namespace

std::string temporary_name(const std::string& path) {
    static const std::string host = host_tag();
    static const std::string rnd = random_tag();
    static std::atomic<unsigned long> counter{0};
    // the pid is read each time: a forked child (same host, random and
    // counter) still differs from its parent
    return path + ".tmp." + host + "." + std::to_string(static_cast<long>(::getpid())) + "." + rnd + "." +
           std::to_string(counter++);
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)), tmp_(temporary_name(path_)) {
    out_.open(tmp_, std::ios::binary | std::ios::trunc);
    if (!out_) throw std::runtime_error("cannot write '" + tmp_ + "' (does the output directory exist?)");
}

AtomicFile::~AtomicFile() {
    if (done_) return;
    out_.close();
    std::error_code ec;
    std::filesystem::remove(tmp_, ec);  // best effort; never throws from a destructor
}

void AtomicFile::commit() {
    if (done_) return;
    out_.flush();
    const bool ok = static_cast<bool>(out_);
    out_.close();
    if (!ok || out_.fail()) throw std::runtime_error("error while writing '" + tmp_ + "' (disk full?)");
    std::error_code ec;
    std::filesystem::rename(tmp_, path_, ec);
    if (ec) throw std::runtime_error("cannot rename '" + tmp_ + "' to '" + path_ + "': " + ec.message());
    done_ = true;
}

void write_text_atomic(const std::string& path, const std::string& text) {
    AtomicFile f(path);
    f.stream() << text;
    f.commit();
}

void append_number(std::string& out, double x) {
    if (x == 0.0) x = 0.0;  // print -0 as 0
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);
    out.append(buf, r.ptr);
}

namespace {

void append_int(std::string& out, long long x) {
    char buf[24];
    const auto r = std::to_chars(buf, buf + sizeof buf, x);
    out.append(buf, r.ptr);
}

void append_vec(std::string& out, const Vec3& v, char sep) {
    append_number(out, v.x());
    out += sep;
    append_number(out, v.y());
    out += sep;
    append_number(out, v.z());
}

std::vector<std::size_t> active_indices(const Particles& p) {
    std::vector<std::size_t> idx;
    idx.reserve(p.size());
    for (std::size_t i = 0; i < p.size(); ++i)
        if (p.active[i]) idx.push_back(i);
    return idx;
}

}  // namespace

void write_vtk_particles(const std::string& path, const Particles& p, double time) {
    const auto idx = active_indices(p);
    const std::string n = std::to_string(idx.size());
    std::string s;
    s.reserve(idx.size() * 200 + 512);
    s += "# vtk DataFile Version 3.0\nshearlab particles t = ";
    append_number(s, time);
    s += " s\nASCII\nDATASET POLYDATA\nFIELD FieldData 1\nTIME 1 1 double\n";
    append_number(s, time);
    s += "\nPOINTS " + n + " double\n";
    for (std::size_t i : idx) {
        append_vec(s, p.x[i], ' ');
        s += '\n';
    }
    s += "VERTICES " + n + " " + std::to_string(2 * idx.size()) + "\n";
    for (std::size_t k = 0; k < idx.size(); ++k) {
        s += "1 ";
        append_int(s, static_cast<long long>(k));
        s += '\n';
    }
    s += "POINT_DATA " + n + "\n";
    auto scalars = [&](const char* name, const char* type, auto&& value) {
        s += std::string("SCALARS ") + name + " " + type + " 1\nLOOKUP_TABLE default\n";
        for (std::size_t i : idx) {
            value(i);
            s += '\n';
        }
    };
    scalars("id", "long", [&](std::size_t i) { append_int(s, static_cast<long long>(p.id[i])); });
    scalars("material", "int", [&](std::size_t i) { append_int(s, p.material[i]); });
    scalars("radius", "double", [&](std::size_t i) { append_number(s, p.radius[i]); });
    auto vectors = [&](const char* name, const std::vector<Vec3>& v) {
        s += std::string("VECTORS ") + name + " double\n";
        for (std::size_t i : idx) {
            append_vec(s, v[i], ' ');
            s += '\n';
        }
    };
    vectors("velocity", p.v);
    vectors("angular_velocity", p.omega);
    vectors("force", p.f);
    write_text_atomic(path, s);
}

void write_csv_particles(const std::string& path, const Particles& p, const MaterialTable& mats) {
    const auto idx = active_indices(p);
    std::string s;
    s.reserve(idx.size() * 250 + 256);
    s += "id,material,radius_m,x_m,y_m,z_m,vx_m_per_s,vy_m_per_s,vz_m_per_s,"
         "wx_rad_per_s,wy_rad_per_s,wz_rad_per_s,fx_N,fy_N,fz_N,fixed\n";
    for (std::size_t i : idx) {
        append_int(s, static_cast<long long>(p.id[i]));
        s += ',';
        s += mats.material(p.material[i]).name;
        s += ',';
        append_number(s, p.radius[i]);
        s += ',';
        append_vec(s, p.x[i], ',');
        s += ',';
        append_vec(s, p.v[i], ',');
        s += ',';
        append_vec(s, p.omega[i], ',');
        s += ',';
        append_vec(s, p.f[i], ',');
        s += p.fixed[i] ? ",1\n" : ",0\n";
    }
    write_text_atomic(path, s);
}

void TimeSeries::add(std::string column, Getter g) {
    if (file_) throw std::logic_error("TimeSeries: columns must be added before open()");
    names_.push_back(std::move(column));
    getters_.push_back(std::move(g));
}

void TimeSeries::add_standard(const Simulation& sim) {
    add("time_s", [](const Simulation& s) { return s.time(); });
    add("step", [](const Simulation& s) { return static_cast<double>(s.steps()); });
    add("contacts", [](const Simulation& s) { return static_cast<double>(s.contacts()); });
    add("kinetic_energy_J", [](const Simulation& s) { return s.particles.kinetic_energy(); });
    add("max_speed_m_per_s", [](const Simulation& s) { return s.particles.max_speed(); });
    for (std::size_t w = 0; w < sim.walls.size(); ++w) {
        const std::string& name = sim.walls[w].name;
        const char* axis[3] = {"x", "y", "z"};
        for (int a = 0; a < 3; ++a)
            add(name + "_f" + axis[a] + "_N", [w, a](const Simulation& s) { return s.walls[w].force[a]; });
        for (int a = 0; a < 3; ++a)
            add(name + "_t" + axis[a] + "_N_m", [w, a](const Simulation& s) { return s.walls[w].torque[a]; });
        for (int a = 0; a < 3; ++a)
            add(name + "_" + axis[a] + "_m", [w, a](const Simulation& s) { return s.walls[w].origin[a]; });
    }
}

void TimeSeries::open(const std::string& path) {
    file_ = std::make_unique<AtomicFile>(path);
    std::string h;
    for (std::size_t c = 0; c < names_.size(); ++c) h += (c ? "," : "") + names_[c];
    file_->stream() << h << '\n';
}

void TimeSeries::sample(const Simulation& sim) {
    if (!file_) return;
    line_.clear();
    for (std::size_t c = 0; c < getters_.size(); ++c) {
        if (c) line_ += ',';
        append_number(line_, getters_[c](sim));
    }
    line_ += '\n';
    file_->stream() << line_;
}

void TimeSeries::close() {
    if (!file_) return;
    file_->commit();
    file_.reset();
}

}  // namespace shearlab
