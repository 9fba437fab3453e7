# The ten ICRA22 test worlds (testing_lvl_1..10, MAPS.md) as the authors ran them: fixed start
# and goal points, 50 episodes per map. Listing them in a suite also marks them as test maps,
# which the world curriculum refuses to train on (curriculum.worlds.maps).
name: testing
description: The ten ICRA22 test worlds testing_lvl_1..10 (fixed start and goal points).
episodes: 50
groups:
  testing: [testing_lvl_1, testing_lvl_2, testing_lvl_3, testing_lvl_4, testing_lvl_5, testing_lvl_6, testing_lvl_7, testing_lvl_8, testing_lvl_9, testing_lvl_10]
