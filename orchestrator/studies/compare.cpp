#include "orchestrator/studies/compare.h"

#include <google/protobuf/descriptor.h>
#include <google/protobuf/util/json_util.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include "plant/common/data_root.h"
#include "plant/common/error.h"
#include "plant/common/files.h"
#include "plant/common/units.h"

namespace phevsim {
namespace pb = google::protobuf;
namespace {

// A summary.json is a few kilobytes; a file much larger is not one (and is not read whole).
constexpr std::streamsize kMaxSummaryBytes = 1 << 20;
// Table columns, characters.
constexpr int kFieldWidth = 44;
constexpr int kValueWidth = 14;
constexpr int kDiffWidth = 12;
constexpr int kPercentWidth = 8;

std::string label_of(const std::string& dir) {
  std::string d = dir;
  while (d.size() > 1 && d.back() == '/') d.pop_back();
  const size_t slash = d.find_last_of('/');
  return slash == std::string::npos ? d : d.substr(slash + 1);
}

// Numbers of `m` (and of its sub-messages, prefixed "energy."), in schema order.
void collect(const pb::Message& m, const std::string& prefix, std::vector<std::pair<std::string, double>>* out) {
  const pb::Descriptor* d = m.GetDescriptor();
  const pb::Reflection* r = m.GetReflection();
  for (int i = 0; i < d->field_count(); ++i) {
    const pb::FieldDescriptor* f = d->field(i);
    if (f->is_repeated()) continue;
    const std::string name = prefix + f->name();
    switch (f->cpp_type()) {
      case pb::FieldDescriptor::CPPTYPE_DOUBLE:
        out->emplace_back(name, r->GetDouble(m, f));
        break;
      case pb::FieldDescriptor::CPPTYPE_FLOAT:
        out->emplace_back(name, r->GetFloat(m, f));
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT64:
        out->emplace_back(name, static_cast<double>(r->GetUInt64(m, f)));
        break;
      case pb::FieldDescriptor::CPPTYPE_INT64:
        out->emplace_back(name, static_cast<double>(r->GetInt64(m, f)));
        break;
      case pb::FieldDescriptor::CPPTYPE_UINT32:
        out->emplace_back(name, r->GetUInt32(m, f));
        break;
      case pb::FieldDescriptor::CPPTYPE_INT32:
        out->emplace_back(name, r->GetInt32(m, f));
        break;
      case pb::FieldDescriptor::CPPTYPE_BOOL:
        out->emplace_back(name, r->GetBool(m, f) ? 1 : 0);
        break;
      case pb::FieldDescriptor::CPPTYPE_MESSAGE:
        collect(r->GetMessage(m, f), name + ".", out);
        break;
      default:
        break;  // strings and enums: the table's head
    }
  }
}

std::string number(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

}  // namespace

FinishedRun read_finished_run(const std::string& dir) {
  const std::string path = join_path(dir, "summary.json");
  if (!file_exists(path)) {
    throw Error(ErrorCode::kInput, path +
                                       ": no summary.json: not a finished run folder (a run writes trace.csv and "
                                       "summary.json into its --out folder when it completes)");
  }
  std::ifstream in(path, std::ios::binary);
  std::string text(static_cast<size_t>(kMaxSummaryBytes) + 1, '\0');
  in.read(&text[0], kMaxSummaryBytes + 1);
  if (in.bad()) throw Error(ErrorCode::kInput, path + ": cannot be read");
  text.resize(static_cast<size_t>(in.gcount()));
  if (static_cast<std::streamsize>(text.size()) > kMaxSummaryBytes) {
    throw Error(ErrorCode::kInput,
                path + ": larger than " + std::to_string(kMaxSummaryBytes) + " bytes: not a phevsim summary");
  }
  FinishedRun run;
  run.dir = dir;
  run.label = label_of(dir);
  pb::util::JsonParseOptions options;
  options.ignore_unknown_fields = false;
  const auto status = pb::util::JsonStringToMessage(text, &run.summary, options);
  if (!status.ok()) {
    throw Error(ErrorCode::kInput, path + ": not a phevsim summary: " + std::string(status.message()));
  }
  return run;
}

CompareTable compare_rows(const std::vector<FinishedRun>& runs) {
  if (runs.empty()) throw Error(ErrorCode::kConfig, "compare: no run folder given");
  CompareTable t;
  std::map<std::string, int> seen;
  for (const FinishedRun& r : runs) {
    const int n = ++seen[r.label];
    t.labels.push_back(n == 1 ? r.label : r.label + "#" + std::to_string(n));
  }
  t.text_rows = {{"scenario", {}}, {"cycle", {}}, {"controller", {}}};
  for (const FinishedRun& r : runs) {
    t.text_rows[0].values.push_back(r.summary.scenario());
    t.text_rows[1].values.push_back(r.summary.cycle());
    t.text_rows[2].values.push_back(r.summary.controller());
  }
  std::vector<std::vector<std::pair<std::string, double>>> numbers(runs.size());
  for (size_t i = 0; i < runs.size(); ++i) collect(runs[i].summary, "", &numbers[i]);
  for (size_t row = 0; row < numbers[0].size(); ++row) {
    CompareTable::Row r;
    r.name = numbers[0][row].first;
    const double first = numbers[0][row].second;
    for (size_t i = 0; i < runs.size(); ++i) {
      const double v = numbers[i][row].second;
      r.values.push_back(v);
      r.diffs.push_back(v - first);
      r.percents.push_back(first != 0 && std::isfinite(first) && std::isfinite(v)
                               ? (v - first) / std::fabs(first) * units::kPercentPerFraction
                               : std::nan(""));
    }
    t.rows.push_back(std::move(r));
  }
  return t;
}

std::string compare_table(const std::vector<FinishedRun>& runs) {
  const CompareTable t = compare_rows(runs);
  // Columns: the first run's value; for every other run its value, its difference
  // from the first and that difference in % of the first.
  std::ostringstream out;
  auto pad = [&](const std::string& s, int width) {
    out << ' ' << std::string(static_cast<size_t>(std::max(0, width - static_cast<int>(s.size()))), ' ') << s;
  };
  auto name_cell = [&](const std::string& name) {
    out << name << std::string(static_cast<size_t>(std::max(0, kFieldWidth - static_cast<int>(name.size()))), ' ');
  };
  name_cell("run");
  for (size_t i = 0; i < t.labels.size(); ++i) {
    pad(t.labels[i], kValueWidth);
    if (i > 0) pad("diff", kDiffWidth), pad("diff %", kPercentWidth);
  }
  out << '\n';
  for (const CompareTable::TextRow& row : t.text_rows) {
    name_cell(row.name);
    for (size_t i = 0; i < row.values.size(); ++i) {
      pad(row.values[i], kValueWidth);
      if (i > 0) pad("", kDiffWidth + 1 + kPercentWidth);
    }
    out << '\n';
  }
  for (const CompareTable::Row& row : t.rows) {
    name_cell(row.name);
    pad(number(row.values[0]), kValueWidth);
    for (size_t i = 1; i < row.values.size(); ++i) {
      pad(number(row.values[i]), kValueWidth);
      pad((row.diffs[i] > 0 ? "+" : "") + number(row.diffs[i]), kDiffWidth);
      char pct[32] = "-";
      if (std::isfinite(row.percents[i])) std::snprintf(pct, sizeof pct, "%+.2f", row.percents[i]);
      pad(pct, kPercentWidth);
    }
    out << '\n';
  }
  return out.str();
}

}  // namespace phevsim
