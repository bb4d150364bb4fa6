"""Trial bags and legacy ride logs -> the docking dataset (pandas tables), plus trial plots.

``agv-dataset build`` reads bags with rosbags (ROS 1 typestore), ``import-legacy`` reads the
legacy robot's ride CSVs, ``plot-trial`` draws a docking procedure. See README.md.
"""
