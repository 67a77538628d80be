// freeform._core: the module, its error class, threads, logging (python/src/bindings.hpp).
#include <pybind11/stl.h>

#include <spdlog/sinks/base_sink.h>
#include <tbb/global_control.h>
#include <tbb/info.h>

#include <memory>
#include <mutex>

#include "bindings.hpp"
#include "freeform/core/error.hpp"
#include "freeform/core/log.hpp"
#include "freeform/version.hpp"

namespace py = pybind11;

namespace freeform::python {
namespace {

// A sink that hands each message to a Python callable.
class PythonSink : public spdlog::sinks::base_sink<std::mutex> {
public:
  explicit PythonSink(py::object callback) : callback_(std::move(callback)) {}
  ~PythonSink() override {
    py::gil_scoped_acquire gil;
    callback_ = py::object();
  }

protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    const std::string level(spdlog::level::to_string_view(msg.level).data(), spdlog::level::to_string_view(msg.level).size());
    const std::string text(msg.payload.data(), msg.payload.size());
    py::gil_scoped_acquire gil;
    try {
      callback_(level, text);
    } catch (py::error_already_set& e) {
      // an exception in a log callback must not unwind through the C++ numerics
      e.discard_as_unraisable("freeform log callback");
    }
  }
  void flush_() override {}

private:
  py::object callback_;
};

// A sink that passes each message on to another logger, which applies its own level and sinks.
class LoggerSink : public spdlog::sinks::base_sink<std::mutex> {
public:
  explicit LoggerSink(std::shared_ptr<spdlog::logger> target) : target_(std::move(target)) {}

protected:
  void sink_it_(const spdlog::details::log_msg& msg) override {
    if (target_->should_log(msg.level)) target_->log(msg.source, msg.level, msg.payload);
  }
  void flush_() override { target_->flush(); }

private:
  std::shared_ptr<spdlog::logger> target_;
};

std::unique_ptr<tbb::global_control>& thread_limit() {
  static std::unique_ptr<tbb::global_control> limit;
  return limit;
}

}  // namespace

struct LogForwarding::State {
  std::shared_ptr<spdlog::logger> previous, forwarding;
};

LogForwarding::LogForwarding(py::object callback) {
  if (callback.is_none()) return;
  state_ = new State;
  state_->previous = logger();
  // the callback hears info and above whatever the stderr level is (progress needs the stages)
  const spdlog::sinks_init_list sinks = {std::make_shared<LoggerSink>(state_->previous),
                                         std::make_shared<PythonSink>(std::move(callback))};
  state_->forwarding = std::make_shared<spdlog::logger>("freeform", sinks);
  state_->forwarding->set_level(std::min(state_->previous->level(), spdlog::level::info));
  set_logger(state_->forwarding);
}

LogForwarding::~LogForwarding() {
  if (!state_) return;
  set_logger(state_->previous);
  {
    // the Python sink drops its callable with the GIL, which the caller may hold
    py::gil_scoped_release unlocked;
    state_->forwarding.reset();
  }
  delete state_;
}

}  // namespace freeform::python

PYBIND11_MODULE(_core, m) {
  m.doc() = "FreeForm's C++ library (the freeform package wraps it; docs/python.md)";
  m.attr("__version__") = FREEFORM_VERSION;
  py::register_exception<freeform::Error>(m, "FreeFormError", PyExc_ValueError);

  m.def(
      "set_threads",
      [](int threads) {
        freeform::require(threads >= 0, "threads must be >= 0 (0: all cores)");
        auto& limit = freeform::python::thread_limit();
        limit.reset();
        const size_t n = threads > 0 ? size_t(threads) : size_t(tbb::info::default_concurrency());
        limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, n);
      },
      py::arg("threads"), "Worker threads of every FreeForm call (0: all cores), as the tools' --threads.");
  m.def(
      "set_log_level",
      [](const std::string& level) {
        const auto l = spdlog::level::from_str(level);
        freeform::require(l != spdlog::level::off || level == "off",
                          "log level '" + level + "' is not one of trace, debug, info, warning, error, critical, off");
        freeform::logger()->set_level(l);
      },
      py::arg("level"), "Level of FreeForm's messages on stderr: debug, info (default), warning, error or off.");

  freeform::python::bind_build(m);
  freeform::python::bind_simulator(m);
  freeform::python::bind_world(m);
  freeform::python::bind_scene(m);
}
