# racingline's TORCS robot: racingline.so, built against the headers of TORCS 1.3.7's source
# (`racingline torcs setup` fetches them into one folder, with src/libs/math as tmath/,
# and calls this with INCLUDE and OUT set).
INCLUDE ?= $(error set INCLUDE to the folder of TORCS's headers)
TORCS_LIB ?= /usr/lib/x86_64-linux-gnu/torcs/lib
OUT ?= racingline.so
CXX ?= g++
CXXFLAGS ?= -O2 -fPIC -Wall -Wno-unused-parameter
INCLUDES = -I$(INCLUDE)

$(OUT): racingline.cpp
	$(CXX) $(CXXFLAGS) -shared $(INCLUDES) -o $@ $< -L$(TORCS_LIB) -lrobottools -ltgf \
	    -Wl,-rpath,$(TORCS_LIB)

.PHONY: clean
clean:
	rm -f $(OUT)
