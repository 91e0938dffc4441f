# rosdep keys this project needs that ros/rosdistro's rosdep/{base,python}.yaml do not define
# (checked against rosdistro 8468e88, 2026-08-22). Add this file as a rosdep source on the boat:
#   echo "yaml file://$HOME/usv_ws/src/usv/rosdep/usv.yaml" | \
#     sudo tee /etc/ros/rosdep/sources.list.d/50-usv.list && rosdep update
python3-mcap:
  debian:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-zstandard:
  debian: [python3-zstandard]
  ubuntu: [python3-zstandard]
python3-lz4:
  debian: [python3-lz4]
  ubuntu: [python3-lz4]
