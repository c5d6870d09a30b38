#include "gannet/drivers/driver_io.hpp"

#include <optional>

#include "driver_io_impl.hpp"

namespace gannet::drivers {

DriverIo::DriverIo()
    : DriverIo([start = std::chrono::steady_clock::now()] {
        return math::Time{std::chrono::duration_cast<math::Duration>(std::chrono::steady_clock::now() - start)};
      }) {}

DriverIo::DriverIo(Clock clock) : clock_(std::move(clock)), impl_(std::make_unique<Impl>()) {}

DriverIo::~DriverIo() { stop(); }

void DriverIo::start() {
  if (impl_->thread.joinable()) return;
  impl_->context.restart();
  impl_->work.emplace(impl_->context.get_executor());
  impl_->thread = std::thread([this] { impl_->context.run(); });
}

void DriverIo::stop() noexcept {
  if (!impl_ || !impl_->thread.joinable()) return;
  impl_->work.reset();
  impl_->context.stop();
  impl_->thread.join();
}

bool DriverIo::running() const noexcept { return impl_ && impl_->thread.joinable(); }

}  // namespace gannet::drivers
