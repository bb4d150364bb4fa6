"""The main job: ROS campaign, headless sweep, datasets, model, evaluation, report."""
