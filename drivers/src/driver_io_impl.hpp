#pragma once
// Private: the Asio side of DriverIo, for the drivers' own sources.

#include <optional>
#include <thread>

#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>

#include "gannet/drivers/driver_io.hpp"

namespace gannet::drivers {

struct DriverIo::Impl {
  boost::asio::io_context context;
  std::optional<boost::asio::executor_work_guard<boost::asio::io_context::executor_type>> work;
  std::thread thread;
};

}  // namespace gannet::drivers
