"""Every default of the language, in one place. POV-Ray 3.7's unless a comment says why not
(see docs/pov-semantics.md sections 1-5)."""

from lang.ir import Antialias, Color, Finish, Interior, Material, Reflection, Settings, Solid

# Settings. POV-Ray reads its size from the command line (Debian's ini: 800x600); a scene
# file that renders on its own needs one, and 320x240 keeps first renders quick.
WIDTH = 320
HEIGHT = 240
ANTIALIAS = Antialias("none")
BACKGROUND = Color(0.0, 0.0, 0.0)
AMBIENT_LIGHT = (1.0, 1.0, 1.0)
MAX_TRACE_LEVEL = 5
MAX_TRACE_LEVEL_LIMIT = 256  # POV-Ray clamps max_trace_level to [1, 256]
ADC_BAILOUT = 1.0 / 255.0

SETTINGS = Settings(WIDTH, HEIGHT, ANTIALIAS, BACKGROUND, AMBIENT_LIGHT, MAX_TRACE_LEVEL,
                    ADC_BAILOUT)

# Camera (POV-Ray's Camera::Init), except `right`: None means x * width/height, because
# POV-Ray's fixed 1.33 stretches every image that is not 4:3.
# look_at and up None: not given (see lang.ir.Camera); POV-Ray's values for them when absent:
CAMERA = dict(kind="perspective", location=(0.0, 0.0, 0.0), look_at=None,
              angle=None, up=None, right=None, sky=(0.0, 1.0, 0.0),
              direction=(0.0, 0.0, 1.0))
CAMERA_LOOK_AT = (0.0, 0.0, 1.0)  # Camera::Init: used by the orthographic sizing rule
CAMERA_UP = (0.0, 1.0, 0.0)

# Lights (LightSource::LightSource): no distance fade unless asked for.
LIGHT = dict(location=(0.0, 0.0, 0.0), color=(1.0, 1.0, 1.0), point_at=(0.0, 0.0, 1.0),
             radius=30.0, falloff=45.0, tightness=0.0, axis1=(1.0, 0.0, 0.0),
             axis2=(0.0, 0.0, 1.0), size1=1, size2=1, jitter=False, seed=0,
             shadowless=False, fade_distance=0.0, fade_power=0.0)

# Finish (Create_Finish).
REFLECTION = Reflection(min=(0.0, 0.0, 0.0), max=(0.0, 0.0, 0.0), falloff=1.0, fresnel=False)
FINISH = Finish(ambient=(0.1, 0.1, 0.1), emission=(0.0, 0.0, 0.0), diffuse=0.6,
                brilliance=1.0, phong=0.0, phong_size=40.0, specular=0.0, roughness=0.05,
                metallic=0.0, reflection=REFLECTION, conserve_energy=False)

# Interior (Parser::Post_Process gives every object one).
INTERIOR = Interior(ior=1.0, fade_distance=0.0, fade_power=0.0, fade_color=(0.0, 0.0, 0.0))

# Pigment: POV-Ray's default is black.
PIGMENT = Solid(Color(0.0, 0.0, 0.0))
MATERIAL = Material(PIGMENT, FINISH, INTERIOR)

# Checker's default colours (POV-Ray's Check_Default_Map: blue, green); gradient's map is
# black to white.
CHECKER_EVEN = Color(0.0, 0.0, 1.0)
CHECKER_ODD = Color(0.0, 1.0, 0.0)
GRADIENT_MAP = ((0.0, Color(0.0, 0.0, 0.0)), (1.0, Color(1.0, 1.0, 1.0)))

# Anti-aliasing parameters when a method is named without them (POV-Ray's +A defaults).
AA_SAMPLES = 3
AA_THRESHOLD = 0.3
AA_DEPTH = 3
