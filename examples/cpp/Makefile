# Builds the example with the system g++ against the fjc staticlib and runs
# the closed loops CI checks. Build the library first:
#   cargo build --release -p fjc
#   make -C examples/cpp test
ROOT := ../..
FJC_INCLUDE := $(ROOT)/fjc/include
FJC_LIB := $(ROOT)/target/release/libfjc.a
CXX ?= g++
CXXFLAGS ?= -std=c++17 -O2 -Wall -Wextra -Werror -pedantic
BUILD := $(ROOT)/target/cpp-example

$(BUILD)/fj_example: main.cpp fj.hpp fj_effort_controller.hpp $(FJC_INCLUDE)/fj.h $(FJC_LIB)
	mkdir -p $(BUILD)
	$(CXX) $(CXXFLAGS) -I$(FJC_INCLUDE) main.cpp $(FJC_LIB) -lpthread -ldl -lm -o $@

$(FJC_LIB):
	@echo "$(FJC_LIB) is missing: run 'cargo build --release -p fjc' in the workspace first" >&2
	@exit 1

# Thresholds: see README.md in this folder.
test: $(BUILD)/fj_example
	$(BUILD)/fj_example --model two_link --rate 1000 --max-e1 1e-5
	$(BUILD)/fj_example --model panda --rate 1000 --max-e1 1e-4

.PHONY: test
