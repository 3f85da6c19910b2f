// policy_demo (C++): the C demo's protocol through the RAII wrapper: observations from stdin
// as hex bit patterns, one per line; actions to stdout the same way, all computed by one
// `act_batch` call.
//
//   c++ -std=c++17 policy_demo.cpp $(pkg-config --cflags --libs policy-ffi) -o policy_demo_cpp
//   ./policy_demo_cpp policy.fpol < observations.txt
#include <cinttypes>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "policy.hpp"

int main(int argc, char **argv) {
    if (argc != 2) {
        std::cerr << "usage: " << argv[0] << " <policy file> < observations\n";
        return 2;
    }
    try {
        policy::Policy::from_file("/nonexistent/policy.fpol");
        std::cerr << "loading a missing file should throw\n";
        return 1;
    } catch (const policy::Error &error) {
        if (error.status() != POLICY_ERR_IO) {
            std::cerr << "unexpected status " << error.status() << ": " << error.what() << "\n";
            return 1;
        }
    }

    policy::Policy policy = policy::Policy::from_file(argv[1]);
    if (policy.has_names()) {
        for (std::size_t i = 0; i < policy.observation_size(); i++) {
            std::cerr << "observation " << i << ": " << policy.observation_name(i) << "\n";
        }
        for (std::size_t i = 0; i < policy.action_size(); i++) {
            std::cerr << "action " << i << ": " << policy.action_name(i) << "\n";
        }
    }

    // every observation, then their actions in one batch call
    std::vector<float> observations, actions;
    std::size_t rows = 0;
    std::string line;
    while (std::getline(std::cin, line)) {
        std::istringstream words(line);
        std::string word;
        const std::size_t before = observations.size();
        while (words >> word) {
            uint32_t bits = static_cast<uint32_t>(std::stoul(word, nullptr, 16));
            float value;
            std::memcpy(&value, &bits, sizeof value);
            observations.push_back(value);
        }
        rows += observations.size() > before;
    }
    policy.act_batch(observations, rows, actions);
    const std::size_t size = policy.action_size();
    for (std::size_t row = 0; row < rows; row++) {
        for (std::size_t a = 0; a < size; a++) {
            uint32_t bits;
            std::memcpy(&bits, &actions[row * size + a], sizeof bits);
            std::printf(a + 1 < size ? "%08" PRIx32 " " : "%08" PRIx32 "\n", bits);
        }
    }
    return 0;
}
