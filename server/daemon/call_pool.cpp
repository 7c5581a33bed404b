#include "call_pool.h"

#include <chrono>
#include <stdexcept>
#include <system_error>
#include <utility>

namespace vortexd::daemon {

CallPool::CallPool(Options options) : options_(options) {
  if (options_.max_workers < 1 || options_.max_waiting < 1 || options_.max_per_key < 1 ||
      options_.max_inline < 0)
    throw std::invalid_argument(
        "CallPool: max_workers, max_waiting and max_per_key must be >= 1, max_inline >= 0");
}

CallPool::~CallPool() {
  std::unique_lock lock(mutex_);
  stopping_ = true;
  work_.notify_all();
  idle_.wait(lock, [this] { return threads_ == 0; });
  std::vector<std::thread> finished = std::move(finished_);
  lock.unlock();
  for (std::thread& t : finished) t.join();
}

std::optional<CallPool::Refusal> CallPool::submit(const std::string& key, const std::string& name,
                                                  std::function<void()> job) {
  std::function<void()> notify;
  {
    std::unique_lock lock(mutex_);
    if (stopping_) return Refusal{"the daemon is shutting down"};
    // Workers not running a job (idle, starting, or not yet started) will take the ready jobs.
    const auto free_workers = static_cast<std::size_t>(options_.max_workers - busy_);
    const bool queue_full =
        ready_.size() >= static_cast<std::size_t>(options_.max_waiting) + free_workers;
    const auto full = [&] {
      return Refusal{"the daemon is busy: its " + std::to_string(options_.max_workers) +
                     " call threads (--threads) are all taken and " +
                     std::to_string(options_.max_waiting) +
                     " calls are waiting for them; retry later"};
    };
    const auto no_thread = [] {
      return Refusal{"the daemon cannot start a call thread (the system refused one); retry later"};
    };
    const bool here = inline_ < options_.max_inline;
    if (key.empty()) {
      if (here) {
        ++inline_;
        lock.unlock();
        job();
        job = nullptr;
        lock.lock();
        --inline_;
        return std::nullopt;
      }
      if (queue_full) return full();
      if (!dispatch(Ready{std::move(job), {}}, lock)) return no_thread();
    } else {
      const auto found = keys_.find(key);
      if (found != keys_.end()) {
        if (found->second.jobs.size() >= static_cast<std::size_t>(options_.max_per_key))
          return Refusal{
              name + " already has " + std::to_string(found->second.jobs.size()) +
              " calls in flight, the most it may have (its calls run one at a time): wait "
              "for an answer before sending more"};
        found->second.jobs.push_back(std::move(job));  // runs after the ones before it
        return std::nullopt;
      }
      if (here) {
        ++inline_;
        keys_[key].jobs.emplace_back();  // the running job's place: later ones queue behind it
        lock.unlock();
        job();
        job = nullptr;
        lock.lock();
        --inline_;
        const auto it = keys_.find(key);
        it->second.jobs.pop_front();
        if (it->second.jobs.empty()) {
          keys_.erase(it);
          return std::nullopt;
        }
        // What queued meanwhile goes to the workers (or, when no thread can start, runs here).
        if (!dispatch(Ready{nullptr, key}, lock)) run_here(key, lock);
      } else {
        if (queue_full) return full();
        keys_[key].jobs.push_back(std::move(job));
        if (!dispatch(Ready{nullptr, key}, lock)) {
          keys_.erase(key);
          return no_thread();
        }
      }
    }
    notify = update_saturation();
  }
  if (notify) notify();
  return std::nullopt;
}

bool CallPool::dispatch(Ready ready, std::unique_lock<std::mutex>& /*lock*/) {
  ready_.push_back(std::move(ready));
  if (ready_.size() <= static_cast<std::size_t>(idle_threads_)) {
    work_.notify_one();
    return true;
  }
  if (threads_ >= options_.max_workers) return true;  // waits for the next free worker
  for (std::thread& t : finished_) t.join();          // they have left the lock for good
  finished_.clear();
  running_.emplace_back();
  const auto self = std::prev(running_.end());
  try {
    *self = std::thread([this, self] { worker(self); });
  } catch (const std::system_error&) {
    // The system refused a thread (TasksMax, memory): the live workers take the job later; with
    // none, the caller takes it back.
    running_.erase(self);
    if (threads_ > 0) return true;
    ready_.pop_back();
    return false;
  }
  ++threads_;
  return true;
}

void CallPool::run_here(const std::string& key, std::unique_lock<std::mutex>& lock) {
  while (true) {
    const auto it = keys_.find(key);
    std::function<void()> job = std::move(it->second.jobs.front());
    lock.unlock();
    job();
    job = nullptr;
    lock.lock();
    const auto again = keys_.find(key);
    again->second.jobs.pop_front();
    if (again->second.jobs.empty()) {
      keys_.erase(again);
      return;
    }
  }
}

void CallPool::worker(std::list<std::thread>::iterator self) {
  std::unique_lock lock(mutex_);
  while (true) {
    if (ready_.empty()) {
      if (stopping_) break;
      ++idle_threads_;
      const bool woken = work_.wait_for(lock, std::chrono::seconds(kIdleSeconds),
                                        [this] { return !ready_.empty() || stopping_; });
      --idle_threads_;
      if (!woken) break;
      continue;
    }
    Ready ready = std::move(ready_.front());
    ready_.pop_front();
    ++busy_;
    std::function<void()> job =
        ready.key.empty() ? std::move(ready.job) : std::move(keys_.at(ready.key).jobs.front());
    std::function<void()> notify = update_saturation();
    lock.unlock();
    if (notify) notify();
    job();
    job = nullptr;  // the call's captures go before the lock is taken again
    lock.lock();
    --busy_;
    if (!ready.key.empty()) {
      const auto it = keys_.find(ready.key);
      it->second.jobs.pop_front();
      if (it->second.jobs.empty()) keys_.erase(it);
      else ready_.push_back(Ready{nullptr, ready.key});  // behind the other keys' calls: fair
    }
    notify = update_saturation();
    if (notify) {
      lock.unlock();
      notify();
      lock.lock();
    }
  }
  finished_.push_back(std::move(*self));
  running_.erase(self);
  --threads_;
  idle_.notify_all();
}

std::function<void()> CallPool::update_saturation() {
  const std::size_t waiting = ready_.size();
  const auto max = static_cast<std::size_t>(options_.max_waiting);
  bool now = saturated_;
  if (!saturated_ && busy_ >= options_.max_workers && waiting * 2 > max) now = true;
  if (saturated_ && waiting * 4 < max) now = false;
  if (now == saturated_) return nullptr;
  saturated_ = now;
  if (!on_saturation_) return nullptr;
  // Called outside mutex_, so two changes may race: each tells the state as it is when it runs,
  // one at a time, and the last one tells the last state.
  // The callback is read when the notice runs, so that one removed by on_saturation() is never
  // called afterwards.
  return [this] {
    const std::lock_guard order(notify_mutex_);
    std::function<void(bool)> callback;
    bool now = false;
    {
      const std::lock_guard lock(mutex_);
      callback = on_saturation_;
      now = saturated_;
    }
    if (callback) callback(now);
  };
}

bool CallPool::saturated() const {
  const std::lock_guard lock(mutex_);
  return saturated_;
}

void CallPool::on_saturation(std::function<void(bool)> callback) {
  const std::lock_guard order(notify_mutex_);  // waits for a notice that is running
  const std::lock_guard lock(mutex_);
  on_saturation_ = std::move(callback);
}

int CallPool::busy() const {
  const std::lock_guard lock(mutex_);
  return busy_;
}

int CallPool::waiting() const {
  const std::lock_guard lock(mutex_);
  return static_cast<int>(ready_.size());
}

int CallPool::threads() const {
  const std::lock_guard lock(mutex_);
  return threads_;
}

}  // namespace vortexd::daemon
