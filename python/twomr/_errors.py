"""The exceptions of twomr. The compiled module raises them; they live in Python so that they
carry their fields as plain attributes and pickle like any other exception."""


class InputError(ValueError):
    """Bad input: a field of a scenario, robot spec, command or call is wrong.

    ``field`` is the path of the field at fault, as the server's JSON-RPC errors name it in
    ``data`` and twomr-sim in its messages: ``"robots[2].params.m"``, ``"solver.rtol"``, ``"dt"``,
    ``"torque[1]"``, ``"width"``. The message starts with it too.
    """

    def __init__(self, message, field=""):
        super().__init__(message)
        self.field = field

    def __reduce__(self):
        return (type(self), (str(self), self.field))


class UnknownRobotError(InputError):
    """A robot id that the simulation does not have. ``robot`` is the id; ``field`` is
    ``"robot"`` for an argument, ``"robots[i]"`` for an item of a render's robot list."""

    def __init__(self, message, field="robot", robot=""):
        super().__init__(message, field)
        self.robot = robot

    def __reduce__(self):
        return (type(self), (str(self), self.field, self.robot))


class SolverError(RuntimeError):
    """The integrator (SUNDIALS CVODE) failed.

    ``t`` is the time reached: for Simulation.step, the last sample time every robot reached,
    where the simulation now stands (its trajectories end there and it stays usable).
    ``cvode_flag`` is CVODE's return flag.
    """

    def __init__(self, message, t=0.0, cvode_flag=0):
        super().__init__(message)
        self.t = t
        self.cvode_flag = cvode_flag

    def __reduce__(self):
        return (type(self), (str(self), self.t, self.cvode_flag))


class RenderError(RuntimeError):
    """A picture could not be drawn for a reason that is the machine's, not the input's (no
    off-screen OpenGL context, no font, PNG encoding failed). ``field`` names what failed."""

    def __init__(self, message, field=""):
        super().__init__(message)
        self.field = field

    def __reduce__(self):
        return (type(self), (str(self), self.field))
