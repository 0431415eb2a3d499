#include "embert/rpc/metrics.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>

#include "absl/strings/str_cat.h"

namespace embert::rpc {
namespace {

[[noreturn]] void RegistrationError(const std::string& why) {
  std::fprintf(stderr, "embert metrics: %s\n", why.c_str());
  std::abort();
}

void AddRelaxed(std::atomic<double>& a, double d) {
  double old = a.load(std::memory_order_relaxed);
  while (!a.compare_exchange_weak(old, old + d, std::memory_order_relaxed)) {
  }
}

bool IsNameStart(char c) { return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_'; }
bool IsDigit(char c) { return c >= '0' && c <= '9'; }

const char* TypeName(MetricType t) {
  switch (t) {
    case MetricType::kCounter:
      return "counter";
    case MetricType::kGauge:
      return "gauge";
    case MetricType::kHistogram:
      return "histogram";
  }
  return "untyped";
}

// a counter or gauge read at scrape time
class FunctionFamily final : public MetricFamily {
 public:
  FunctionFamily(std::string name, std::string help, MetricType type, std::function<double()> read)
      : MetricFamily(std::move(name), std::move(help), type, {}), read_(std::move(read)) {}

 private:
  void WriteSamples(std::string* out) const override {
    absl::StrAppend(out, name(), " ", FormatSampleValue(read_()), "\n");
  }
  const std::function<double()> read_;
};

void WriteChild(const MetricFamily& f, const std::string& labels, const Counter& c, std::string* out) {
  absl::StrAppend(out, f.name(), labels, labels.empty() ? "" : "}", " ", c.value(), "\n");
}

void WriteChild(const MetricFamily& f, const std::string& labels, const Gauge& g, std::string* out) {
  absl::StrAppend(out, f.name(), labels, labels.empty() ? "" : "}", " ", FormatSampleValue(g.value()), "\n");
}

}  // namespace

void Gauge::Add(double d) { AddRelaxed(value_, d); }

Histogram::Histogram(std::vector<double> bounds)
    : bounds_(std::move(bounds)), buckets_(new std::atomic<uint64_t>[bounds_.size() + 1]) {
  for (size_t i = 0; i < bounds_.size(); ++i) {
    if (!std::isfinite(bounds_[i]) || (i > 0 && bounds_[i] <= bounds_[i - 1])) {
      RegistrationError("histogram bounds must be finite and strictly increasing");
    }
  }
  for (size_t i = 0; i <= bounds_.size(); ++i) buckets_[i].store(0, std::memory_order_relaxed);
}

void Histogram::Observe(double value) {
  // the first bound >= value (le is inclusive); NaN and values above the last go to +Inf
  const size_t k =
      std::isnan(value)
          ? bounds_.size()
          : static_cast<size_t>(std::lower_bound(bounds_.begin(), bounds_.end(), value) - bounds_.begin());
  buckets_[k].fetch_add(1, std::memory_order_relaxed);
  AddRelaxed(sum_, value);
}

Histogram::Snapshot Histogram::Read() const {
  Snapshot s;
  s.cumulative.resize(bounds_.size() + 1);
  uint64_t total = 0;
  for (size_t i = 0; i <= bounds_.size(); ++i) {
    total += buckets_[i].load(std::memory_order_relaxed);
    s.cumulative[i] = total;
  }
  s.sum = sum_.load(std::memory_order_relaxed);
  return s;
}

std::vector<double> LatencyBucketsSeconds() {
  return {0.0001, 0.00025, 0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10};
}

std::vector<double> ExponentialBuckets(double start, double factor, int count) {
  if (!(start > 0) || !(factor > 1) || count < 1) {
    RegistrationError(absl::StrCat("exponential buckets need start > 0, factor > 1 and count >= 1 (got ",
                                   start, ", ", factor, ", ", count, ")"));
  }
  std::vector<double> b;
  for (double v = start; static_cast<int>(b.size()) < count; v *= factor) b.push_back(v);
  return b;
}

absl::Status ValidateMetricName(std::string_view name) {
  bool ok = !name.empty() && (IsNameStart(name[0]) || name[0] == ':');
  for (char c : name) ok = ok && (IsNameStart(c) || IsDigit(c) || c == ':');
  if (ok) return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("metric name '", std::string(name), "' is not [a-zA-Z_:][a-zA-Z0-9_:]*"));
}

absl::Status ValidateLabelName(std::string_view name) {
  bool ok = !name.empty() && IsNameStart(name[0]);
  for (char c : name) ok = ok && (IsNameStart(c) || IsDigit(c));
  if (!ok) {
    return absl::InvalidArgumentError(
        absl::StrCat("label name '", std::string(name), "' is not [a-zA-Z_][a-zA-Z0-9_]*"));
  }
  if (name.substr(0, 2) == "__" || name == "le") {
    return absl::InvalidArgumentError(
        absl::StrCat("label name '", std::string(name), "' is reserved (__* and le)"));
  }
  return absl::OkStatus();
}

std::string EscapeHelp(std::string_view help) {
  std::string out;
  out.reserve(help.size());
  for (char c : help) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += c;
    }
  }
  return out;
}

std::string EscapeLabelValue(std::string_view value) {
  std::string out;
  out.reserve(value.size());
  for (char c : value) {
    if (c == '\\') {
      out += "\\\\";
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '"') {
      out += "\\\"";
    } else {
      out += c;
    }
  }
  return out;
}

std::string FormatSampleValue(double v) {
  if (std::isnan(v)) return "NaN";
  if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
  // whole numbers (counts, bytes) as integers while a double holds them exactly
  if (std::trunc(v) == v && std::fabs(v) < 9007199254740992.0) return absl::StrCat(static_cast<int64_t>(v));
  char buf[32];
  auto [end, ec] = std::to_chars(buf, buf + sizeof(buf), v, std::chars_format::general);
  return std::string(buf, end);
}

MetricFamily::MetricFamily(std::string name, std::string help, MetricType type,
                           std::vector<std::string> label_names)
    : name_(std::move(name)), help_(std::move(help)), type_(type), label_names_(std::move(label_names)) {
  if (absl::Status s = ValidateMetricName(name_); !s.ok()) RegistrationError(std::string(s.message()));
  for (size_t i = 0; i < label_names_.size(); ++i) {
    if (absl::Status s = ValidateLabelName(label_names_[i]); !s.ok()) {
      RegistrationError(absl::StrCat(name_, ": ", s.message()));
    }
    for (size_t k = 0; k < i; ++k) {
      if (label_names_[k] == label_names_[i])
        RegistrationError(absl::StrCat(name_, ": label '", label_names_[i], "' twice"));
    }
  }
}

void MetricFamily::WriteText(std::string* out) const {
  absl::StrAppend(out, "# HELP ", name_, " ", EscapeHelp(help_), "\n");
  absl::StrAppend(out, "# TYPE ", name_, " ", TypeName(type_), "\n");
  WriteSamples(out);
}

std::string MetricFamily::LabelText(const std::vector<std::string>& values, std::string_view extra) const {
  if (values.empty() && extra.empty()) return "";
  std::string out = "{";
  for (size_t i = 0; i < values.size(); ++i) {
    absl::StrAppend(&out, i > 0 ? "," : "", label_names_[i], "=\"", EscapeLabelValue(values[i]), "\"");
  }
  if (!extra.empty()) absl::StrAppend(&out, values.empty() ? "" : ",", std::string(extra));
  return out;
}

template <typename T>
T& Family<T>::WithLabels(const std::vector<std::string>& values) {
  if (values.size() != label_names().size()) {
    RegistrationError(absl::StrCat(name(), ": ", values.size(), " label values for ", label_names().size(),
                                   " label names"));
  }
  absl::MutexLock l(&mu_);
  std::unique_ptr<T>& child = children_[values];
  if (child == nullptr) child = make_();
  return *child;
}

template <typename T>
void Family<T>::ForEach(const std::function<void(const std::vector<std::string>&, const T&)>& fn) const {
  absl::MutexLock l(&mu_);
  for (const auto& [values, child] : children_) fn(values, *child);
}

template <typename T>
void Family<T>::WriteSamples(std::string* out) const {
  absl::MutexLock l(&mu_);
  for (const auto& [values, child] : children_) {
    if constexpr (std::is_same_v<T, Histogram>) {
      const Histogram::Snapshot s = child->Read();
      const std::vector<double>& bounds = child->bounds();
      for (size_t i = 0; i <= bounds.size(); ++i) {
        const std::string le = i < bounds.size() ? FormatSampleValue(bounds[i]) : "+Inf";
        absl::StrAppend(out, name(), "_bucket", LabelText(values, absl::StrCat("le=\"", le, "\"")), "} ",
                        s.cumulative[i], "\n");
      }
      // _count is the +Inf bucket's count, read once, so that the two always agree
      const std::string labels = LabelText(values);
      const char* close = labels.empty() ? "" : "}";
      absl::StrAppend(out, name(), "_sum", labels, close, " ", FormatSampleValue(s.sum), "\n");
      absl::StrAppend(out, name(), "_count", labels, close, " ", s.count(), "\n");
    } else {
      WriteChild(*this, LabelText(values), *child, out);
    }
  }
}

template class Family<Counter>;
template class Family<Gauge>;
template class Family<Histogram>;

MethodCalls::MethodCalls(CounterFamily& family, std::string method)
    : family_(family), method_(std::move(method)) {}

void MethodCalls::Record(absl::StatusCode code) {
  int c = static_cast<int>(code);
  if (c < 0 || c >= static_cast<int>(by_code_.size())) c = static_cast<int>(absl::StatusCode::kUnknown);
  Counter* counter = by_code_[c].load(std::memory_order_acquire);
  if (counter == nullptr) {
    // WithLabels returns the same child to every racer
    counter = &family_.WithLabels({method_, absl::StatusCodeToString(static_cast<absl::StatusCode>(c))});
    by_code_[c].store(counter, std::memory_order_release);
  }
  counter->Increment();
}

CounterFamily& MetricRegistry::AddCounterFamily(std::string name, std::string help,
                                                std::vector<std::string> label_names) {
  auto f =
      std::make_unique<CounterFamily>(std::move(name), std::move(help), MetricType::kCounter,
                                      std::move(label_names), [] { return std::make_unique<Counter>(); });
  CounterFamily& ref = *f;
  Add(std::move(f));
  return ref;
}

GaugeFamily& MetricRegistry::AddGaugeFamily(std::string name, std::string help,
                                            std::vector<std::string> label_names) {
  auto f = std::make_unique<GaugeFamily>(std::move(name), std::move(help), MetricType::kGauge,
                                         std::move(label_names), [] { return std::make_unique<Gauge>(); });
  GaugeFamily& ref = *f;
  Add(std::move(f));
  return ref;
}

HistogramFamily& MetricRegistry::AddHistogramFamily(std::string name, std::string help,
                                                    std::vector<std::string> label_names,
                                                    std::vector<double> bounds) {
  Histogram check(bounds);  // refuses bad bounds now rather than at first use
  auto f = std::make_unique<HistogramFamily>(
      std::move(name), std::move(help), MetricType::kHistogram, std::move(label_names),
      [bounds = std::move(bounds)] { return std::make_unique<Histogram>(bounds); });
  HistogramFamily& ref = *f;
  Add(std::move(f));
  return ref;
}

Counter& MetricRegistry::AddCounter(std::string name, std::string help) {
  return AddCounterFamily(std::move(name), std::move(help), {}).WithLabels({});
}

Gauge& MetricRegistry::AddGauge(std::string name, std::string help) {
  return AddGaugeFamily(std::move(name), std::move(help), {}).WithLabels({});
}

Histogram& MetricRegistry::AddHistogram(std::string name, std::string help, std::vector<double> bounds) {
  return AddHistogramFamily(std::move(name), std::move(help), {}, std::move(bounds)).WithLabels({});
}

void MetricRegistry::AddCounterFunction(std::string name, std::string help, std::function<double()> read) {
  Add(std::make_unique<FunctionFamily>(std::move(name), std::move(help), MetricType::kCounter,
                                       std::move(read)));
}

void MetricRegistry::AddGaugeFunction(std::string name, std::string help, std::function<double()> read) {
  Add(std::make_unique<FunctionFamily>(std::move(name), std::move(help), MetricType::kGauge,
                                       std::move(read)));
}

void MetricRegistry::Add(std::unique_ptr<MetricFamily> family) {
  absl::MutexLock l(&mu_);
  for (const auto& f : families_) {
    if (f->name() == family->name())
      RegistrationError(absl::StrCat("metric '", family->name(), "' added twice"));
  }
  families_.push_back(std::move(family));
}

std::string MetricRegistry::TextFormat() const {
  // families are never removed: write them without the registry's lock, so that a
  // function metric may take locks of its own
  std::vector<const MetricFamily*> families;
  {
    absl::MutexLock l(&mu_);
    for (const auto& f : families_) families.push_back(f.get());
  }
  std::string out;
  for (const MetricFamily* f : families) f->WriteText(&out);
  return out;
}

}  // namespace embert::rpc
