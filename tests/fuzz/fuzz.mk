# The libFuzzer targets and what each is linked from; driven by tests/fuzz/run_fuzz.sh:
#   make -f tests/fuzz/fuzz.mk ROOT=<source tree> OUT=<build>/fuzz CXX=clang++ [TARGETS=...]
# Every source is compiled once into OUT/obj (shared by all the targets that need it, with -MMD
# header dependencies), so only what changed is rebuilt. Files whose name contains "openmesh" get
# -fexceptions -frtti like in the CMake build; everything else is compiled as the kernel is.

ROOT ?= $(abspath $(dir $(lastword $(MAKEFILE_LIST)))/../..)
OUT ?= $(ROOT)/build/fuzz
CXX ?= clang++
EIGEN_FLAGS ?= -isystem /usr/include/eigen3

ALL_TARGETS := model mesh_ply mesh_obj mesh_stl mesh_off mesh_vtk mesh_vtp cell_complex landmarks shape_list \
               scanner_frame scanner_stream wedge itn digimatic opto script cloud allowlist image
TARGETS ?= $(ALL_TARGETS)

SANITIZE := -fsanitize=address,undefined -fno-sanitize-recover=undefined
CXXFLAGS := -std=c++20 -O1 -g -fno-omit-frame-pointer $(SANITIZE) -fsanitize=fuzzer-no-link \
            -Wall -Wextra -Werror -DEIGEN_MPL2_ONLY -DSSM_VERSION_STRING_FROM_BUILD='"fuzz"' \
            -I$(ROOT)/src -I$(ROOT)/include -I$(ROOT)/firmware-host/src -I$(ROOT)/tools/ssmkit -I$(ROOT)/tools \
            -I$(ROOT)/tests/fuzz $(EIGEN_FLAGS)
LDFLAGS := $(SANITIZE) -fsanitize=fuzzer
LIBS := -lOpenMeshCore -lhidapi-hidraw -lusb-1.0 -lz -lpthread

CORE := src/core/arena.cpp src/core/crc32c.cpp src/core/diagnostics.cpp src/core/file_io.cpp \
        src/core/status.cpp src/core/zlib_inflate.cpp
MESH := src/mesh/mesh_io.cpp src/mesh/mesh_preflight.cpp src/mesh/mesh_validate.cpp \
        src/mesh/openmesh_io.cpp src/mesh/stl_reader.cpp src/mesh/triangle_mesh.cpp \
        src/mesh/edge_list.cpp \
        src/mesh/vtk_legacy.cpp src/mesh/vtk_xml.cpp $(CORE)
# firmware-host links only the C ABI; of it, the parsers need ssm_crc32c (host_abi_shim.cpp).
HOST := firmware-host/src/host_error.cpp tests/fuzz/host_abi_shim.cpp $(CORE)

model_SRCS := tests/fuzz/model_loader_fuzz.cpp src/model/model_file.cpp src/model/shape_model.cpp \
              src/model/procrustes.cpp $(CORE)
mesh_ply_SRCS := tests/fuzz/mesh_ply_fuzz.cpp $(MESH)
mesh_obj_SRCS := tests/fuzz/mesh_obj_fuzz.cpp $(MESH)
mesh_stl_SRCS := tests/fuzz/mesh_stl_fuzz.cpp $(MESH)
mesh_off_SRCS := tests/fuzz/mesh_off_fuzz.cpp $(MESH)
mesh_vtk_SRCS := tests/fuzz/mesh_vtk_fuzz.cpp $(MESH)
mesh_vtp_SRCS := tests/fuzz/mesh_vtp_fuzz.cpp $(MESH)
cell_complex_SRCS := tests/fuzz/cell_complex_fuzz.cpp src/correspond/cell_complex.cpp $(CORE)
landmarks_SRCS := tests/fuzz/landmarks_fuzz.cpp src/population/population_files.cpp \
                  src/population/population.cpp src/cranio/measurements.cpp \
                  src/cranio/head_indices.cpp \
                  src/cranio/who_head_circumference.cpp $(MESH)
shape_list_SRCS := tests/fuzz/shape_list_fuzz.cpp tools/ssmkit/shape_list.cpp $(MESH)
scanner_frame_SRCS := tests/fuzz/scanner_frame_fuzz.cpp firmware-host/src/scanner_protocol.cpp $(HOST)
scanner_stream_SRCS := tests/fuzz/scanner_stream_fuzz.cpp firmware-host/src/scanner_protocol.cpp $(HOST)
DECODERS := firmware-host/src/decoders.cpp $(HOST)
wedge_SRCS := tests/fuzz/wedge_fuzz.cpp $(DECODERS)
itn_SRCS := tests/fuzz/itn_fuzz.cpp $(DECODERS)
digimatic_SRCS := tests/fuzz/digimatic_fuzz.cpp $(DECODERS)
opto_SRCS := tests/fuzz/opto_fuzz.cpp $(DECODERS)
DEVICES := firmware-host/src/calipers.cpp firmware-host/src/device.cpp \
           firmware-host/src/scanner_protocol.cpp $(DECODERS)
script_SRCS := tests/fuzz/script_fuzz.cpp $(DEVICES)
cloud_SRCS := tests/fuzz/cloud_fuzz.cpp firmware-host/src/cloud_import.cpp $(HOST)
allowlist_SRCS := tests/fuzz/allowlist_fuzz.cpp $(DEVICES)
image_SRCS := tests/fuzz/image_fuzz.cpp src/image/inrimage_io.cpp src/image/metaimage_io.cpp \
              src/image/nifti_io.cpp src/image/nrrd_io.cpp src/image/volume_codec.cpp \
              src/image/gzip_io.cpp src/image/volume_write.cpp $(CORE)

obj = $(patsubst %.cpp,$(OUT)/obj/%.o,$(sort $(1)))

all: $(foreach t,$(TARGETS),$(OUT)/$(t)_fuzz)

define target_rule
$(OUT)/$(1)_fuzz: $$(call obj,$$($(1)_SRCS))
	@echo "  LINK $$(notdir $$@)"
	@$$(CXX) $$(LDFLAGS) $$^ $$(LIBS) -o $$@.tmp
	@mv $$@.tmp $$@
endef
$(foreach t,$(ALL_TARGETS),$(eval $(call target_rule,$(t))))

$(OUT)/obj/%.o: $(ROOT)/%.cpp $(lastword $(MAKEFILE_LIST))
	@mkdir -p $(@D)
	@echo "  CXX  $*.cpp"
	@$(CXX) $(CXXFLAGS) $(if $(findstring openmesh,$(notdir $<)),-fexceptions -frtti,-fno-exceptions -fno-rtti) \
	  -MMD -MP -c $< -o $@

-include $(shell find $(OUT)/obj -name '*.d' 2>/dev/null)

list:
	@echo $(ALL_TARGETS)

.PHONY: all list
.DELETE_ON_ERROR:
