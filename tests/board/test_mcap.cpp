// The MCAP writer and reader (board/record/mcap.hpp) and the recordings' JSON (board/record/json.hpp): a round trip,
// every truncation of a file, a damaged chunk, and doubles that read back to the same bits.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "board/record/mcap.hpp"
#include "board/record/json.hpp"

using namespace aware;

namespace {

std::string temp(const char* name) { return (std::filesystem::temp_directory_path() / name).string(); }

// Writes `messages` messages on two channels, a chunk every ~2 KB, plus metadata and an attachment.
void write_sample(const std::string& path, int messages) {
  mcap::Writer w;
  std::string error;
  mcap::Writer::Options opt;
  opt.chunk_bytes = 2048;
  REQUIRE(w.open(path, opt, &error));
  const std::uint16_t s = w.add_schema("test.Value", "jsonschema", R"({"type":"object"})");
  const std::uint16_t a = w.add_channel(s, "/a", "json", {{"k", "v"}});
  const std::uint16_t b = w.add_channel(s, "/b", "json");
  REQUIRE(w.add_metadata("aware.config", {{"method", "static:500"}}));
  REQUIRE(w.add_attachment({5, 0, "policy.int8", "application/octet-stream", std::string("\x00\x01\x02", 3)}));
  for (int i = 0; i < messages; ++i) {
    const std::string body = "{\"i\":" + std::to_string(i) + "}";
    REQUIRE(w.write(i % 3 == 0 ? b : a, 1000u * static_cast<std::uint64_t>(i), body));
  }
  REQUIRE(w.close(&error));
}

struct Read {
  mcap::ReadReport report;
  std::vector<int> values;
  std::vector<std::string> topics;
  int metadata = 0, attachments = 0;
};

Read read(const std::string& path) {
  Read r;
  mcap::ReadHandlers h;
  h.channel = [&](const mcap::Channel& c) { r.topics.push_back(c.topic); };
  h.metadata = [&](const std::string&, const mcap::KeyValues&) { ++r.metadata; };
  h.attachment = [&](const mcap::Attachment& a) { r.attachments += a.data.size() == 3 ? 1 : 0; };
  h.message = [&](const mcap::Message& m) {
    const std::string s(reinterpret_cast<const char*>(m.data), m.size);
    r.values.push_back(std::atoi(s.c_str() + 5));
    return true;
  };
  std::string error;
  REQUIRE(mcap::read_file(path, h, &r.report, &error));
  return r;
}

}  // namespace

TEST_CASE("mcap: a written file reads back whole, with its summary and CRCs") {
  const std::string path = temp("aware_test_mcap.mcap");
  write_sample(path, 500);
  const Read r = read(path);
  CHECK(r.report.complete);
  CHECK_FALSE(r.report.truncated);
  CHECK(r.report.problem.empty());
  CHECK(r.report.data_crc_checked);
  CHECK(r.report.summary_crc_checked);
  CHECK(r.report.chunks > 5);
  REQUIRE(r.values.size() == 500);
  for (int i = 0; i < 500; ++i) CHECK(r.values[i] == i);
  CHECK(r.topics == std::vector<std::string>{"/a", "/b"});
  CHECK(r.metadata == 1);
  CHECK(r.attachments == 1);
  REQUIRE(r.report.have_statistics);
  CHECK(r.report.statistics_messages == 500);
  CHECK(r.report.statistics_channel_counts.at(1) == 167);  // /b: every third
  CHECK(r.report.read_bytes == r.report.file_bytes);
}

TEST_CASE("mcap: every truncation reads up to its last complete chunk and loses nothing before it") {
  const std::string path = temp("aware_test_mcap_full.mcap");
  const std::string cut = temp("aware_test_mcap_cut.mcap");
  write_sample(path, 300);
  std::ifstream f(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const Read full = read(path);
  std::size_t last_count = 0;
  for (std::size_t n = 8; n < bytes.size(); n += 7) {
    std::ofstream(cut, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(n));
    const Read r = read(cut);
    INFO("cut at " << n << " of " << bytes.size());
    CHECK_FALSE(r.report.complete);
    CHECK(r.report.truncated);
    CHECK(r.values.size() >= last_count);  // more file, never fewer messages
    CHECK(r.values.size() <= full.values.size());
    for (std::size_t i = 0; i < r.values.size(); ++i) REQUIRE(r.values[i] == static_cast<int>(i));
    last_count = r.values.size();
  }
  CHECK(last_count == full.values.size());  // the data section was whole before the summary went
}

TEST_CASE("mcap: a damaged chunk is skipped and said, the rest still reads") {
  const std::string path = temp("aware_test_mcap_bad.mcap");
  write_sample(path, 300);
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  const std::size_t at = bytes.find("{\"i\":150}");
  REQUIRE(at != std::string::npos);
  bytes[at + 5] = '9';  // message 150 now says 950: its chunk's CRC no longer holds
  std::ofstream(path, std::ios::binary) << bytes;
  const Read r = read(path);
  CHECK_FALSE(r.report.complete);
  CHECK(r.report.chunk_crc_errors == 1);
  CHECK_FALSE(r.report.data_crc_ok);
  CHECK(r.report.problem.find("CRC") != std::string::npos);
  CHECK(r.values.size() < 300);
  CHECK(r.values.size() > 200);
  CHECK(std::find(r.values.begin(), r.values.end(), 950) == r.values.end());
  CHECK(std::find(r.values.begin(), r.values.end(), 151) == r.values.end());  // its chunk, skipped whole
  CHECK(r.values.back() == 299);
}

TEST_CASE("mcap: what is not an MCAP file is refused with a reason") {
  const std::string path = temp("aware_test_mcap_not.mcap");
  std::ofstream(path) << "# .PCD v0.7\n";
  mcap::ReadReport report;
  std::string error;
  CHECK_FALSE(mcap::read_file(path, {}, &report, &error));
  CHECK(error.find("not an MCAP file") != std::string::npos);
  CHECK_FALSE(mcap::read_file(temp("aware_no_such_file.mcap"), {}, &report, &error));
}

TEST_CASE("mcap: random bytes after a valid header never crash the reader") {
  std::mt19937 rng(7);
  const std::string path = temp("aware_test_mcap_noise.mcap");
  for (int trial = 0; trial < 200; ++trial) {
    std::string bytes("\x89MCAP0\r\n", 8);
    std::uniform_int_distribution<int> byte(0, 255), len(0, 400);
    const int n = len(rng);
    for (int i = 0; i < n; ++i) bytes.push_back(static_cast<char>(byte(rng)));
    std::ofstream(path, std::ios::binary) << bytes;
    mcap::ReadReport report;
    std::string error;
    CHECK(mcap::read_file(path, {}, &report, &error));
    CHECK_FALSE(report.complete);
  }
}

TEST_CASE("record json: doubles read back to the same bits, base64 round trips, bad text is refused") {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1e6, 1e6);
  for (int i = 0; i < 1000; ++i) {
    const double x = u(rng) * std::pow(10.0, static_cast<int>(rng() % 20) - 10);
    record::json::Value v;
    std::string error;
    const std::string text = record::json::Out().num("x", x).integer("n", -123456789012345678LL).done();
    REQUIRE(record::json::parse(text.data(), text.size(), &v, &error));
    CHECK(v.number_or("x", 0.0) == x);
    CHECK(v.int_or("n", 0) == -123456789012345678LL);
  }
  for (std::size_t n = 0; n < 40; ++n) {
    std::string raw;
    for (std::size_t i = 0; i < n; ++i) raw.push_back(static_cast<char>(rng()));
    std::string back;
    REQUIRE(record::json::unbase64(record::json::base64(raw.data(), raw.size()), &back));
    CHECK(back == raw);
  }
  std::string back;
  CHECK_FALSE(record::json::unbase64("abc", &back));
  CHECK_FALSE(record::json::unbase64("a=bc", &back));
  record::json::Value v;
  std::string error;
  for (const char* bad : {"", "{", "{\"a\":}", "[1,2", "{\"a\":1}x", "nul", "\"abc"}) {
    CHECK_FALSE(record::json::parse(bad, std::strlen(bad), &v, &error));
  }
  std::string deep(100, '[');
  CHECK_FALSE(record::json::parse(deep.data(), deep.size(), &v, &error));
  const char* nan_text = R"({"x":null,"s":"a\"b\u00e9"})";
  REQUIRE(record::json::parse(nan_text, std::strlen(nan_text), &v, &error));
  CHECK(std::isnan(v.number_or("x", 0.0)));
  CHECK(v.get("s")->text == "a\"b\xc3\xa9");
}
