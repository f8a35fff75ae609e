# mk/model_c.mk: compiled-in models, the C form of models/*.json that a flight build links
# instead of parsing JSON on board (tools/sbms_tools/model_c.py, models/README.md).
#
#   $(MODEL_C) IN.json -o OUT.c --name SYMBOL   the generator, for any fragment's recipe
#   $(MODEL_C_GEN)/<model>_model.c              every models/*.json and tests/models/*.json,
#                                               symbol sbms_model_c_<model>, for
#                                               tests/test_model_c.c and test_model_c_float.c
#                                               (each model against the JSON loader's, bit
#                                               for bit, in double and in float)

PYTHON3      ?= /usr/bin/python3
MODEL_C_TOOL := tools/sbms_tools/model_c.py tools/sbms_tools/model.py
MODEL_C       = PYTHONPATH=tools $(PYTHON3) -m sbms_tools.model_c
MODEL_C_GEN  := $(BUILD_DIR)/gen/models

MODEL_C_JSONS := $(sort $(wildcard models/*.json)) $(sort $(wildcard tests/models/*.json))
MODEL_C_NAMES := $(basename $(notdir $(MODEL_C_JSONS)))
MODEL_C_SRCS  := $(MODEL_C_NAMES:%=$(MODEL_C_GEN)/%_model.c)
TEST_MODEL_C_OBJS       := $(MODEL_C_NAMES:%=$(TOBJ)/gen/models/%_model.o)
TEST_MODEL_C_FLOAT_OBJS := $(MODEL_C_NAMES:%=$(TST)/float/obj/gen/models/%_model.o)

$(MODEL_C_GEN)/%_model.c: models/%.json $(MODEL_C_TOOL)
	$(call msg,GEN,$@)
	@mkdir -p $(@D)
	$(Q)$(MODEL_C) $< -o $@ --name sbms_model_c_$*
$(MODEL_C_GEN)/%_model.c: tests/models/%.json $(MODEL_C_TOOL)
	$(call msg,GEN,$@)
	@mkdir -p $(@D)
	$(Q)$(MODEL_C) $< -o $@ --name sbms_model_c_$*
.SECONDARY: $(MODEL_C_SRCS)

# compiled like the core (strict flags), with the sanitizers of the test programs
$(TOBJ)/gen/models/%_model.o: $(MODEL_C_GEN)/%_model.c
	$(call compile,$(CORE_CFLAGS) $(SAN_FLAGS) -g)
$(TST)/float/obj/gen/models/%_model.o: $(MODEL_C_GEN)/%_model.c
	$(call compile,$(CORE_CFLAGS) -DSBMS_REAL_FLOAT $(SAN_FLAGS) -g)

# each test program links every generated model; the list of models is compiled in as
# X(name, "path") X(...) ...
MODEL_C_LIST := '-DSBMS_MODEL_C_LIST=$(foreach j,$(MODEL_C_JSONS),X($(basename $(notdir $(j))),"$(j)"))'
TEST_EXTRA_test_model_c := $(TEST_MODEL_C_OBJS)
$(TOBJ)/tests/test_model_c.o: HOST_CFLAGS += $(MODEL_C_LIST)
# the float build: the float core and loader of mk/proofs.mk ($(FLOAT_LIB)) first, as for
# tests/test_float.c, so that every sbms_* symbol comes from the float build
TEST_EXTRA_test_model_c_float = $(TEST_MODEL_C_FLOAT_OBJS) $(FLOAT_LIB)
$(TOBJ)/tests/test_model_c_float.o: HOST_CFLAGS += -DSBMS_REAL_FLOAT $(MODEL_C_LIST)
$(TOBJ)/tests/test_model_c_float.o: tests/test_model_c.c

ALL_OBJS += $(TEST_MODEL_C_OBJS) $(TEST_MODEL_C_FLOAT_OBJS)
