"""Pedestrian behaviour from trajectories and keypoints: orientation, attention, activity maps; crossings."""
