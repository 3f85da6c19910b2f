// policy.hpp: a small RAII wrapper over policy_ffi.h. A Policy owns its handle (freed by the
// destructor, movable, not copyable); every failing status throws policy::Error.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "policy_ffi.h"

namespace policy {

// A non-OK status from the C ABI.
class Error : public std::runtime_error {
  public:
    explicit Error(policy_status status) : std::runtime_error(policy_status_message(status)), status_(status) {}
    policy_status status() const noexcept { return status_; }

  private:
    policy_status status_;
};

inline void check(policy_status status) {
    if (status != POLICY_OK) {
        throw Error(status);
    }
}

class Policy {
  public:
    static Policy from_file(const std::string &path) {
        PolicyHandle *handle = nullptr;
        check(policy_load_file(path.c_str(), &handle));
        return Policy(handle);
    }

    static Policy from_bytes(const std::vector<uint8_t> &bytes) {
        PolicyHandle *handle = nullptr;
        check(policy_load_bytes(bytes.data(), bytes.size(), &handle));
        return Policy(handle);
    }

    std::size_t observation_size() const {
        std::size_t size = 0;
        check(policy_observation_size(handle_.get(), &size));
        return size;
    }

    std::size_t action_size() const {
        std::size_t size = 0;
        check(policy_action_size(handle_.get(), &size));
        return size;
    }

    // Writes the action for `observation` into `action` (resized to the action size).
    void act(const std::vector<float> &observation, std::vector<float> &action) const {
        action.resize(action_size());
        check(policy_act(handle_.get(), observation.data(), observation.size(), action.data(), action.size()));
    }

    // Writes the actions of `rows` observations (laid out one after the other in `observations`)
    // into `actions` (resized to rows x the action size): one batch call, the bits of `act`.
    void act_batch(const std::vector<float> &observations, std::size_t rows, std::vector<float> &actions) const {
        std::size_t observation_size = 0;
        check(policy_observation_size(handle_.get(), &observation_size));
        if (observations.size() != rows * observation_size) {
            throw Error(POLICY_ERR_OBSERVATION_LENGTH);
        }
        actions.resize(rows * action_size());
        std::size_t failed_row = 0;
        check(policy_act_batch(handle_.get(), observations.data(), rows, observation_size, actions.data(),
                               action_size(), &failed_row));
    }

    // Whether the file names its observations and actions.
    bool has_names() const {
        std::size_t len = 0;
        return policy_observation_name(handle_.get(), 0, nullptr, 0, &len) != POLICY_ERR_NO_NAMES;
    }

    std::string observation_name(std::size_t index) const { return name(policy_observation_name, index); }
    std::string action_name(std::size_t index) const { return name(policy_action_name, index); }

  private:
    struct Free {
        void operator()(PolicyHandle *handle) const noexcept { policy_free(handle); }
    };

    explicit Policy(PolicyHandle *handle) : handle_(handle) {}

    using NameFn = policy_status (*)(const PolicyHandle *, std::size_t, char *, std::size_t, std::size_t *);

    std::string name(NameFn get, std::size_t index) const {
        std::size_t len = 0;
        policy_status status = get(handle_.get(), index, nullptr, 0, &len);
        if (status != POLICY_ERR_BUFFER_TOO_SMALL) {
            check(status);
        }
        std::string name(len + 1, '\0');
        check(get(handle_.get(), index, &name[0], name.size(), &len));
        name.resize(len);
        return name;
    }

    std::unique_ptr<PolicyHandle, Free> handle_;
};

}  // namespace policy
