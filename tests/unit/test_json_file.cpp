// Reading a JSON input file: a key given twice in one object is refused with
// its JSON path (the parser would keep the last value and drop the first
// without a word), and a number beyond the range of a double (1e400) is
// refused with its line and column, as a syntax error is.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "study/io/json_reader.hpp"
#include "tests/temp_dir.hpp"

namespace shearlab {
namespace {

std::string error_of(const std::string& path) {
    try {
        (void)load_json_file(path);
    } catch (const SpecError& e) {
        return e.what();
    }
    return "";
}

std::string write(const test::TempDir& d, const std::string& name, const std::string& text) {
    const std::string p = (d.path() / name).string();
    std::ofstream(p) << text;
    return p;
}

}  // namespace

TEST(JsonFile, AKeyTwiceInOneObjectIsRefusedWithItsPath) {
    const test::TempDir d("json_file");
    const std::string top = write(d, "top.json", "{\"a\": 1, \"b\": 2, \"a\": 3}");
    std::string e = error_of(top);
    EXPECT_NE(e.find("top.json"), std::string::npos) << e;
    EXPECT_NE(e.find("/a"), std::string::npos) << e;
    EXPECT_NE(e.find("twice"), std::string::npos) << e;
    const std::string nested =
        write(d, "nested.json",
              "{\"tests\": [{\"name\": \"x\", \"file\": \"a\"}, {\"name\": \"y\", \"v\": [1, {\"k\": 1, \"k\": 2}]}]}");
    e = error_of(nested);
    EXPECT_NE(e.find("/tests/1/v/1/k"), std::string::npos) << e;
    // the same key in different objects, and in sibling objects of an array, is fine
    const std::string ok = write(d, "ok.json", "{\"a\": {\"a\": 1}, \"b\": [{\"a\": 1}, {\"a\": 2}], \"c\": [1, 2]}");
    EXPECT_EQ(error_of(ok), "");
    const nlohmann::json j = load_json_file(ok);
    EXPECT_EQ(j["b"][1]["a"], 2);
    EXPECT_EQ(j["a"]["a"], 1);
}

TEST(JsonFile, ANumberBeyondADoubleIsRefusedWithItsLine) {
    const test::TempDir d("json_file");
    const std::string p = write(d, "big.json", "{\n  \"s\": \"1e999 in a string is text\",\n  \"x\": [1, 1e400]\n}");
    const std::string e = error_of(p);
    EXPECT_NE(e.find("big.json"), std::string::npos) << e;
    EXPECT_NE(e.find("1e400"), std::string::npos) << e;
    EXPECT_NE(e.find("line 3"), std::string::npos) << e;
    EXPECT_EQ(e.find("json.exception"), std::string::npos) << e;
}

// A directory given as the file: said as such (it read as a syntax error at line 1).
TEST(JsonFile, ADirectoryIsNotAFile) {
    const test::TempDir d("json_dir");
    const std::string e = error_of(d.path().string());
    EXPECT_NE(e.find("got a directory"), std::string::npos) << e;
}

}  // namespace shearlab
