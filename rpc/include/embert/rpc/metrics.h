// Prometheus metrics of both daemons: counters, gauges and histograms with
// fixed buckets, each in a family with a fixed list of label names, kept in a
// MetricRegistry that writes the text exposition format 0.0.4
// (metrics_endpoint.h serves it over HTTP).
//
//   MetricRegistry metrics;
//   Counter& steps = metrics.AddCounter("embertd_steps_total", "Steps answered.");
//   auto& rpcs = metrics.AddCounterFamily("embertd_rpcs_total", "Calls.", {"method", "code"});
//   Histogram& latency = metrics.AddHistogram("embertd_step_latency_seconds", "...",
//                                             LatencyBucketsSeconds());
//   steps.Increment();
//   rpcs.WithLabels({"Step", "OK"}).Increment();
//   latency.Observe(0.004);
//   std::string text = metrics.TextFormat();
//
// Histograms are cumulative buckets (le = upper bound, inclusive) with _sum and
// _count, so that the histograms of several replicas add up.
//
// Thread safety: everything is thread-safe. Counter::Increment, Gauge::Set/Add
// and Histogram::Observe are lock-free (relaxed atomics); WithLabels takes the
// family's lock, so a hot path keeps the reference it returns (children live
// as long as the registry). Registration mistakes (an invalid or repeated
// name, a wrong number of label values, unsorted buckets) are programming
// errors: they print the reason to stderr and abort.
#ifndef EMBERT_RPC_METRICS_H_
#define EMBERT_RPC_METRICS_H_

#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "absl/base/thread_annotations.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"

namespace embert::rpc {

// A count that only goes up.
class Counter {
 public:
  void Increment(uint64_t n = 1) { value_.fetch_add(n, std::memory_order_relaxed); }
  uint64_t value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<uint64_t> value_{0};
};

// A value that goes up and down.
class Gauge {
 public:
  void Set(double v) { value_.store(v, std::memory_order_relaxed); }
  void Add(double d);
  double value() const { return value_.load(std::memory_order_relaxed); }

 private:
  std::atomic<double> value_{0};
};

// Observations counted into fixed buckets. bounds: the buckets' finite upper
// bounds, strictly increasing; an implicit +Inf bucket follows. A value equal
// to a bound falls in that bound's bucket; NaN falls in +Inf alone (and makes
// the sum NaN).
class Histogram {
 public:
  explicit Histogram(std::vector<double> bounds);

  void Observe(double value);

  struct Snapshot {
    std::vector<uint64_t> cumulative;  // [bounds + 1]: observations <= each bound, then all
    double sum = 0;
    uint64_t count() const { return cumulative.empty() ? 0 : cumulative.back(); }
  };
  Snapshot Read() const;
  const std::vector<double>& bounds() const { return bounds_; }

 private:
  const std::vector<double> bounds_;
  std::unique_ptr<std::atomic<uint64_t>[]> buckets_;  // [bounds + 1], not cumulative
  std::atomic<double> sum_{0};
};

// Bucket bounds in seconds for latencies from 0.1 ms to 10 s (1-2.5-5 steps).
std::vector<double> LatencyBucketsSeconds();
// start, start*factor, ... (`count` bounds); start > 0, factor > 1.
std::vector<double> ExponentialBuckets(double start, double factor, int count);

// Metric names: [a-zA-Z_:][a-zA-Z0-9_:]*; label names: [a-zA-Z_][a-zA-Z0-9_]*,
// not starting with "__" and not "le" (histograms' own). INVALID_ARGUMENT
// naming the name otherwise.
absl::Status ValidateMetricName(std::string_view name);
absl::Status ValidateLabelName(std::string_view name);

// The text format's escaping: HELP text escapes '\\' and newline; label values
// also '"'.
std::string EscapeHelp(std::string_view help);
std::string EscapeLabelValue(std::string_view value);
// A sample value as the text format writes it: shortest round-trip decimal,
// "+Inf", "-Inf", "NaN".
std::string FormatSampleValue(double v);

enum class MetricType { kCounter, kGauge, kHistogram };

// One metric name with its HELP, TYPE and label names, and its children (one
// per distinct list of label values).
class MetricFamily {
 public:
  MetricFamily(std::string name, std::string help, MetricType type, std::vector<std::string> label_names);
  virtual ~MetricFamily() = default;
  MetricFamily(const MetricFamily&) = delete;
  MetricFamily& operator=(const MetricFamily&) = delete;

  const std::string& name() const { return name_; }
  // Appends "# HELP", "# TYPE" and every sample to *out.
  void WriteText(std::string* out) const;

 protected:
  // Appends the children's samples.
  virtual void WriteSamples(std::string* out) const = 0;
  // `{a="x",b="y"` with escaped values (no closing brace); "" when no labels
  // and no `extra`. `extra` (e.g. `le="0.5"`) goes last.
  std::string LabelText(const std::vector<std::string>& values, std::string_view extra = "") const;
  const std::vector<std::string>& label_names() const { return label_names_; }

 private:
  const std::string name_;
  const std::string help_;
  const MetricType type_;
  const std::vector<std::string> label_names_;
};

// A family of Counters, Gauges or Histograms.
template <typename T>
class Family final : public MetricFamily {
 public:
  // `make` builds a child (histograms need their bounds).
  Family(std::string name, std::string help, MetricType type, std::vector<std::string> label_names,
         std::function<std::unique_ptr<T>()> make)
      : MetricFamily(std::move(name), std::move(help), type, std::move(label_names)),
        make_(std::move(make)) {}

  // The child with these label values (one per label name, in order), created
  // at first use; the reference stays valid as long as the family.
  T& WithLabels(const std::vector<std::string>& values);

  // Calls fn(label values, child) for each child, in label-value order.
  void ForEach(const std::function<void(const std::vector<std::string>&, const T&)>& fn) const;

 private:
  void WriteSamples(std::string* out) const override;

  const std::function<std::unique_ptr<T>()> make_;
  mutable absl::Mutex mu_;
  std::map<std::vector<std::string>, std::unique_ptr<T>> children_ ABSL_GUARDED_BY(mu_);
};

using CounterFamily = Family<Counter>;
using GaugeFamily = Family<Gauge>;
using HistogramFamily = Family<Histogram>;

// The calls of one RPC method by their final status code, as children
// {method="...", code="OK"} of a {method, code} counter family. Record is
// lock-free once a code has been seen.
class MethodCalls {
 public:
  MethodCalls(CounterFamily& family, std::string method);
  // Counts one call that finished with `code` (codes outside gRPC's 17 count as UNKNOWN).
  void Record(absl::StatusCode code);

 private:
  CounterFamily& family_;
  const std::string method_;
  std::array<std::atomic<Counter*>, 17> by_code_{};
};

// Every metric of a daemon. Families are written in the order they were added.
class MetricRegistry {
 public:
  MetricRegistry() = default;
  MetricRegistry(const MetricRegistry&) = delete;
  MetricRegistry& operator=(const MetricRegistry&) = delete;

  // Families with label names; the unlabelled forms return their one child.
  CounterFamily& AddCounterFamily(std::string name, std::string help, std::vector<std::string> label_names);
  GaugeFamily& AddGaugeFamily(std::string name, std::string help, std::vector<std::string> label_names);
  HistogramFamily& AddHistogramFamily(std::string name, std::string help,
                                      std::vector<std::string> label_names, std::vector<double> bounds);
  Counter& AddCounter(std::string name, std::string help);
  Gauge& AddGauge(std::string name, std::string help);
  Histogram& AddHistogram(std::string name, std::string help, std::vector<double> bounds);

  // An unlabelled counter or gauge whose value `read` returns at each scrape
  // (a count or size another part already keeps). `read` runs on the scraping
  // thread with no lock of the registry held; it must outlive the registry's use.
  void AddCounterFunction(std::string name, std::string help, std::function<double()> read);
  void AddGaugeFunction(std::string name, std::string help, std::function<double()> read);

  // The text exposition format 0.0.4 of every family, each ending in '\n'.
  std::string TextFormat() const;

 private:
  void Add(std::unique_ptr<MetricFamily> family);

  mutable absl::Mutex mu_;
  std::vector<std::unique_ptr<MetricFamily>> families_ ABSL_GUARDED_BY(mu_);
};

}  // namespace embert::rpc

#endif  // EMBERT_RPC_METRICS_H_
