# rosdep keys of the TRMS stack's Python dependencies that come from PyPI (the project pins
# their versions in requirements.txt and constraints.txt). Register this file once, then rosdep
# resolves every package.xml under src/:
#
#   echo "yaml file://$PWD/rosdep/trms.yaml" | sudo tee /etc/ros/rosdep/sources.list.d/50-trms.list
#   rosdep update && rosdep install --from-paths src --ignore-src -y
#
# test/test_package_xml.py holds every package.xml to the imports of its code, and every key
# here to a pinned requirement.
python3-mcap-pip:
  debian: {pip: {packages: [mcap]}}
  ubuntu: {pip: {packages: [mcap]}}
python3-rosbags-pip:
  debian: {pip: {packages: [rosbags]}}
  ubuntu: {pip: {packages: [rosbags]}}
python3-distributed-pip:
  debian: {pip: {packages: [distributed]}}
  ubuntu: {pip: {packages: [distributed]}}
python3-zstandard-pip:
  debian: {pip: {packages: [zstandard]}}
  ubuntu: {pip: {packages: [zstandard]}}
python3-lz4-pip:
  debian: {pip: {packages: [lz4]}}
  ubuntu: {pip: {packages: [lz4]}}
python3-hypothesis-pip:
  debian: {pip: {packages: [hypothesis]}}
  ubuntu: {pip: {packages: [hypothesis]}}
python3-sympy-pip:
  debian: {pip: {packages: [sympy]}}
  ubuntu: {pip: {packages: [sympy]}}
python3-websockets-pip:
  debian: {pip: {packages: [websockets]}}
  ubuntu: {pip: {packages: [websockets]}}
