# kinhand_ros: the front door. Every target sets up whatever is missing first (tools/setup.sh).
.PHONY: setup test run demo bench soak clean help

SHELL := /bin/bash
# A shell with the virtualenv (the ROS prefix) and both built packages. DDS stays on loopback,
# with a shared-memory segment large enough for depth images (params/fastdds_kinect.xml).
ENV := . .venv/bin/activate && . install/setup.bash && \
	export ROS_AUTOMATIC_DISCOVERY_RANGE=$${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST} && \
	export FASTRTPS_DEFAULT_PROFILES_FILE=$${FASTRTPS_DEFAULT_PROFILES_FILE:-$(CURDIR)/params/fastdds_kinect.xml}
ROS_ARGS ?=
PYTEST_ARGS ?=

help:
	@echo 'make demo   run the corrector on the built-in simulated scene and print the tables'
	@echo 'make test   run the test suite'
	@echo 'make run    start the corrector node (extra arguments: ROS_ARGS="-r depth/image_raw:=...")'
	@echo 'make bench  print the benchmark table'
	@echo 'make setup  create .venv and build the packages (done by every target)'

setup:
	@bash tools/setup.sh

test: setup
	@$(ENV) && python -m pytest $(PYTEST_ARGS)

run: setup
	@$(ENV) && exec python -m kinhand_ros.node --ros-args \
		--params-file params/corrector.yaml $(ROS_ARGS)

demo: setup
	@$(ENV) && python -m kinhand_ros.demo

bench: setup
	@$(ENV) && python -m kinhand_ros.bench

soak: setup
	@$(ENV) && python -m kinhand_ros.bench.soak

clean:
	rm -rf build install log out .cache
