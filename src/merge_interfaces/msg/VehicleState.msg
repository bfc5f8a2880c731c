# One vehicle. Positions are in the SUMO network frame "map" (x along the highway's travel direction, y left;
# metres), taken at the FRONT-bumper centre, as SUMO reports them.
string id            # SUMO vehicle id; "ego" for the ego
float64 x            # m, map frame, front-bumper centre
float64 y            # m, map frame, front-bumper centre
float64 s            # m, path coordinate of the front bumper along the ego's route (0 = ego start);
                     #    highway cars are projected onto that route (the highway is the ego's route past the merge)
float64 speed        # m/s, >= 0, along the vehicle's lane
float64 accel        # m/s^2, longitudinal, positive forward
float64 length       # m, bumper to bumper
bool on_ego_path     # true once any part of the vehicle is past the merge point, i.e. on the ego's route
