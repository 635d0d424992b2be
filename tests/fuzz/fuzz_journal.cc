// libFuzzer harness for the journal reader (tuner/eval/journal.h): every line of
// the input through parse_journal_record (a record it accepts must format back
// to a line that parses to the same bits), then the input as a journal file
// resumed by Journal (behind a valid header unless the input brings its own),
// with lookups, refusals and a sample check on what it preloaded. A
// JournalError is the expected answer to a bad file; any other exception
// escapes and aborts (a finding), as do crashes, hangs and sanitizer reports.
//
// Build and run: tests/fuzz/run.sh (docs/DEVELOPING.md, "Fuzzing and sanitizers").
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "tuner/eval/journal.h"

namespace {

const std::string& journal_path() {
  static const std::string p =
      (std::filesystem::temp_directory_path() / ("ddtune-fuzz-journal-" + std::to_string(::getpid()))).string();
  return p;
}

// The header line a journal opened with header "fuzz" has.
const std::string& fuzz_header_line() {
  static const std::string line = [] {
    { ddtune::Journal j(journal_path(), "fuzz", false); }
    std::ifstream in(journal_path(), std::ios::binary);
    std::string l;
    std::getline(in, l);
    return l + "\n";
  }();
  return line;
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  std::vector<ddtune::JournalRecord> records;
  for (std::size_t pos = 0; pos < text.size();) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const auto r = ddtune::parse_journal_record(text.substr(pos, end - pos));
    pos = end + 1;
    if (!r) continue;
    const auto back = ddtune::parse_journal_record(ddtune::format_journal_record(*r));
    if (!back || back->problem != r->problem || back->gains != r->gains || !same_bits(back->values, r->values)) {
      std::fprintf(stderr, "a parsed record does not survive format + parse\n");
      std::abort();
    }
    if (records.size() < 16) records.push_back(*r);
  }

  const std::string& header = fuzz_header_line();
  {
    std::ofstream out(journal_path(), std::ios::binary | std::ios::trunc);
    out << (text.rfind("ddtune-journal", 0) == 0 ? text : header + text);
  }
  try {
    ddtune::Journal j(journal_path(), "fuzz", true);
    if (j.preloaded() + j.ignored() > static_cast<long>(text.size()) + 1) {
      std::fprintf(stderr, "more records than lines\n");
      std::abort();
    }
    long parity = 0;
    for (const auto& r : records) {
      ddtune::Gains g;
      for (int i = 0; i < ddtune::Gains::kSize; ++i) std::memcpy(&g[i], &r.gains[static_cast<std::size_t>(i)], 8);
      j.verify_once(r.problem, 8, [&](const ddtune::Gains&, const std::vector<double>& v) {
        return (v.size() + static_cast<std::size_t>(parity++)) % 3 != 0;
      });
      std::vector<double> v;
      if (j.lookup(r.problem, g, v)) {
        for (double x : v)
          if (!std::isfinite(x)) {
            std::fprintf(stderr, "a non-finite value was replayed\n");
            std::abort();
          }
        j.refuse(r.problem, g);
        if (j.lookup(r.problem, g, v)) {
          std::fprintf(stderr, "a refused record was replayed\n");
          std::abort();
        }
      }
    }
    if (j.refused() > j.preloaded()) {
      std::fprintf(stderr, "more records refused than preloaded\n");
      std::abort();
    }
  } catch (const ddtune::JournalError&) {
    // expected: not a journal, another header or format
  }
  return 0;
}
