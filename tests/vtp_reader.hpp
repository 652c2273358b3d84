// A reader of VTK XML PolyData (.vtp) files for the tests, written from the VTK
// file-format description and sharing no code with the writer
// (study/io/vtp_output.*): it finds the DataArray tags by text, reads their
// attributes, and decodes the appended block byte by byte as little-endian
// (UInt64 or UInt32 size headers, as header_type says), so a writer that
// got the offsets, the headers or the byte order wrong fails here.
#pragma once

#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace shearlab::test {

struct VtpDataArray {
    std::map<std::string, std::string> attr;  // type, Name, NumberOfComponents, format, offset, ...
    std::string section;                      // FieldData, PointData, CellData, Points, Verts, Lines
    std::vector<double> values;               // decoded, every type widened to double
    std::string ascii;                        // the element's text for format="ascii"
};

struct VtpFile {
    std::map<std::string, std::string> root;   // attributes of VTKFile
    std::map<std::string, std::string> piece;  // attributes of Piece
    std::vector<VtpDataArray> arrays;
    std::size_t block_bytes = 0;  // bytes between '_' and the closing newline of AppendedData

    [[nodiscard]] const VtpDataArray& get(const std::string& section, const std::string& name) const {
        for (const VtpDataArray& a : arrays)
            if (a.section == section && a.attr.at("Name") == name) return a;
        throw std::runtime_error("no " + section + " array " + name);
    }
    [[nodiscard]] double field(const std::string& name) const { return std::stod(get("FieldData", name).ascii); }
};

inline std::map<std::string, std::string> xml_attributes(const std::string& tag) {
    std::map<std::string, std::string> a;
    std::size_t p = 0;
    while ((p = tag.find('=', p)) != std::string::npos) {
        std::size_t k = p;
        while (k > 0 && tag[k - 1] != ' ' && tag[k - 1] != '<') --k;
        const std::size_t q0 = tag.find('"', p), q1 = tag.find('"', q0 + 1);
        if (q0 == std::string::npos || q1 == std::string::npos) throw std::runtime_error("bad tag " + tag);
        a[tag.substr(k, p - k)] = tag.substr(q0 + 1, q1 - q0 - 1);
        p = q1 + 1;
    }
    return a;
}

inline std::uint64_t read_le(const unsigned char* b, std::size_t bytes) {
    std::uint64_t v = 0;
    for (std::size_t k = 0; k < bytes; ++k) v |= static_cast<std::uint64_t>(b[k]) << (8 * k);
    return v;
}

inline double decode_value(const std::string& type, const unsigned char* b) {
    if (type == "Float64") {
        const std::uint64_t u = read_le(b, 8);
        double d;
        std::memcpy(&d, &u, 8);
        return d;
    }
    if (type == "Float32") {
        const auto u = static_cast<std::uint32_t>(read_le(b, 4));
        float f;
        std::memcpy(&f, &u, 4);
        return f;
    }
    if (type == "Int64") return static_cast<double>(static_cast<std::int64_t>(read_le(b, 8)));
    if (type == "Int32") return static_cast<double>(static_cast<std::int32_t>(read_le(b, 4)));
    if (type == "UInt8") return static_cast<double>(b[0]);
    throw std::runtime_error("unexpected type " + type);
}

inline std::size_t type_size(const std::string& type) {
    if (type == "Float64" || type == "Int64" || type == "UInt64") return 8;
    if (type == "Float32" || type == "Int32" || type == "UInt32") return 4;
    if (type == "UInt8" || type == "Int8") return 1;
    throw std::runtime_error("unexpected type " + type);
}

inline VtpFile read_vtp(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw std::runtime_error("cannot open " + path);
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string s = ss.str();
    const std::string open_block = "<AppendedData encoding=\"raw\">";
    const std::size_t ab = s.find(open_block);
    if (ab == std::string::npos) throw std::runtime_error(path + ": no raw AppendedData");
    const std::size_t base = s.find('_', ab) + 1;
    const std::string head = s.substr(0, ab);
    VtpFile f;
    const std::size_t root = head.find("<VTKFile");
    f.root = xml_attributes(head.substr(root, head.find('>', root) - root));
    const std::size_t piece = head.find("<Piece");
    f.piece = xml_attributes(head.substr(piece, head.find('>', piece) - piece));
    const std::size_t header_bytes = f.root.at("header_type") == "UInt64" ? 8 : 4;
    if (f.root.at("byte_order") != "LittleEndian") throw std::runtime_error(path + ": not little-endian");
    const auto* bytes = reinterpret_cast<const unsigned char*>(s.data());
    std::size_t end_of_blocks = 0;
    std::size_t p = 0;
    while ((p = head.find("<DataArray", p)) != std::string::npos) {
        const std::size_t close = head.find('>', p);
        VtpDataArray a;
        a.attr = xml_attributes(head.substr(p, close - p));
        // the innermost open section before this tag
        std::size_t best = 0;
        for (const char* sec : {"FieldData", "PointData", "CellData", "Points", "Verts", "Lines"}) {
            const std::size_t at = head.rfind(std::string("<") + sec, p);
            if (at != std::string::npos && at >= best) {
                best = at;
                a.section = sec;
            }
        }
        if (a.attr.at("format") == "ascii") {
            const std::size_t e = head.find("</DataArray>", close);
            a.ascii = head.substr(close + 1, e - close - 1);
        } else {
            if (a.attr.at("format") != "appended") throw std::runtime_error(path + ": unexpected format");
            const std::size_t at = base + std::stoull(a.attr.at("offset"));
            const std::uint64_t n = read_le(bytes + at, header_bytes);
            const std::size_t w = type_size(a.attr.at("type"));
            if (n % w != 0) throw std::runtime_error(path + ": block size not a multiple of the type size");
            if (at + header_bytes + n > s.size()) throw std::runtime_error(path + ": block beyond the file");
            for (std::uint64_t k = 0; k < n / w; ++k)
                a.values.push_back(decode_value(a.attr.at("type"), bytes + at + header_bytes + k * w));
            end_of_blocks = std::max<std::size_t>(end_of_blocks, at + header_bytes + n);
        }
        f.arrays.push_back(std::move(a));
        p = close;
    }
    const std::string tail = "\n  </AppendedData>\n</VTKFile>\n";
    if (s.compare(end_of_blocks, std::string::npos, tail) != 0)
        throw std::runtime_error(path + ": the appended block is not followed by the closing tags");
    f.block_bytes = end_of_blocks - base;
    return f;
}

}  // namespace shearlab::test
