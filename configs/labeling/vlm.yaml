# Contact labels from a vision-language model (paper appendix "Contact State Label Acquisition").
# Any OpenAI-compatible chat-completions endpoint works (a local server too: set api_key_env: null,
# and allow_insecure_http: true unless it speaks https).
endpoint: https://api.openai.com/v1/chat/completions
model: gpt-4o
api_key_env: OPENAI_API_KEY   # the key is read from this environment variable, never stored
allow_insecure_http: false    # true accepts a plain http:// endpoint (a local server): key and
                              # images then travel unencrypted. Redirects are never followed.
timeout_s: 30
max_retries: 3                # connection errors, timeouts, HTTP 429/5xx; backoff doubles
retry_backoff_s: 2.0
concurrency: 4                # requests in flight per episode
temperature: 0.0
max_tokens: 1                 # the answer is one digit; null to omit the field
sample_hz: 0.3333333333       # the paper samples the wrist camera at 1/3 Hz
# Mode filter over [i - K//2, i + K//2] after nearest-neighbour imputation. Measured on 400
# synthetic episodes (200-320 frames, contact 60-150 frames, answers flipped at rate r):
# accuracy is flat for K <= 45 and falls for K >= 91 (r=0: 90.8% at K<=45, 86.8% at 91).
window: 31
eliminate_with_gripper: true  # a '1' while the gripper is open or shut on nothing becomes 0
refine_with_gripper: true     # the same test on every frame after imputation
camera_template: "{arm}_wrist"
gripper: {}                   # closed_width / open_width: from the robot's gripper config
                              # (robot.gripper.grasp.empty_closed / open_threshold), unless set
system_prompt: >-
  You are an expert in analyzing images from robotic arm grasping operations.
  You will receive an image from the hand-eye camera.
  Your task is to analyze this image according to the specific conditions provided by the user
  and determine if those conditions are met.
  Return '1' if the conditions are satisfied and '0' if they are not.
  Do not provide any additional explanation.
user_prompt: |-
  Analyze the provided image and determine whether:
  - The robotic gripper has grasped/touched {target} or its edge (return 1)
  - The gripper is visibly closed (return 1)
  - Neither condition is met (return 0)
