#include "core/thread_pool.h"

#include <unistd.h>

#include <cstring>

namespace ssm {
Status ThreadPool::start(unsigned thread_count, Diagnostics& diag) {
  stop();
  if (thread_count == 0) {
    const long online = sysconf(_SC_NPROCESSORS_ONLN);
    thread_count = online > 0 ? static_cast<unsigned>(online) : 1;
  }
  if (thread_count > kMaxThreads) {
    thread_count = kMaxThreads;
  }
  stopping_ = false;
  // Worker indices 1..n-1; the caller of parallel_for is worker 0.
  for (unsigned i = 0; i + 1 < thread_count; ++i) {
    starts_[i] = WorkerStart{this, i + 1, generation_};
    const int error = pthread_create(&threads_[i], nullptr, worker_main, &starts_[i]);
    if (error != 0) {
      stop();
      return diag.fail(Status::kOutOfMemory, "thread pool: cannot start worker %u of %u: %s", i + 1,
                       thread_count, std::strerror(error));
    }
    ++worker_count_;
  }
  // Wait for every worker to be up: a thread's start-up can allocate (TLS, the sanitizers'
  // thread state), and callers count on no allocation after start().
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [&] { return running_workers_ == worker_count_; });
  return Status::kOk;
}

void ThreadPool::stop() {
  if (worker_count_ == 0) {
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
    ++generation_;
  }
  wake_.notify_all();
  for (unsigned i = 0; i < worker_count_; ++i) {
    pthread_join(threads_[i], nullptr);
  }
  worker_count_ = 0;
  running_workers_ = 0;
}

void* ThreadPool::worker_main(void* argument) {
  auto* start = static_cast<WorkerStart*>(argument);
  ThreadPool* pool = start->pool;
  const unsigned worker = start->worker;
  uint64_t seen = start->generation;
  {
    std::lock_guard<std::mutex> lock(pool->mutex_);
    ++pool->running_workers_;
  }
  pool->done_.notify_all();
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(pool->mutex_);
      pool->wake_.wait(lock, [&] { return pool->generation_ != seen; });
      seen = pool->generation_;
      if (pool->stopping_) {
        return nullptr;
      }
    }
    pool->run_chunks(worker);
    {
      std::lock_guard<std::mutex> lock(pool->mutex_);
      --pool->busy_workers_;
    }
    pool->done_.notify_one();
  }
}

void ThreadPool::run_chunks(unsigned worker) {
  for (;;) {
    const size_t begin = next_.fetch_add(grain_, std::memory_order_relaxed);
    if (begin >= count_) {
      return;
    }
    const size_t end = begin + grain_ < count_ ? begin + grain_ : count_;
    function_(user_, begin, end, worker);
  }
}

void ThreadPool::parallel_for(size_t count, size_t grain, RangeFunction fn, void* user) {
  if (count == 0) {
    return;
  }
  grain = grain == 0 ? 1 : grain;
  if (worker_count_ == 0 || count <= grain) {
    fn(user, 0, count, 0);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    function_ = fn;
    user_ = user;
    count_ = count;
    grain_ = grain;
    next_.store(0, std::memory_order_relaxed);
    busy_workers_ = worker_count_;
    ++generation_;
  }
  wake_.notify_all();
  run_chunks(0);
  std::unique_lock<std::mutex> lock(mutex_);
  done_.wait(lock, [&] { return busy_workers_ == 0; });
}

}  // namespace ssm
