// A kinescore game client in C#: live repetitions, status, events and frames of the sessions of a
// `kinescore serve` as C# events, and the control queries (start, stop, summaries, profiles).
// The keys and messages are those of docs/protocol.md.
//
//     using (var client = KinescoreClient.Connect("tcp/127.0.0.1:7447", receiveOnThread: true))
//     {
//         client.RepReceived += rep => Console.WriteLine(rep.Index + " " + rep.Score);
//         client.Listen();
//         StartReply started = client.StartSession("kinect-1", "deep_squat");
//     }
//
// The events are raised one at a time, in the order the messages arrived (across keys: a session's
// last rep comes before its "finished" status), either on a background thread of the client's
// (receiveOnThread) or on the thread that calls Poll() — a game's main thread, once per frame, so that
// handlers may touch the scene. The control calls block until the service answers: on a game's main
// thread, run them in Task.Run.

using System;
using System.Collections.Generic;
using System.Text;
using System.Threading;

namespace Kinescore
{
    public sealed class KinescoreClient : IDisposable
    {
        public const string DefaultEndpoint = "tcp/127.0.0.1:7447";

        readonly bool ownsSession;
        readonly List<Subscription> subscriptions = new List<Subscription>();

        public ZenohSession Zenoh { get; private set; }

        public event Action<Rep> RepReceived;
        public event Action<Status> StatusReceived;
        public event Action<SessionEvent> EventReceived;
        public event Action<Summary> SummaryReceived;
        public event Action<FrameResult> FrameReceived;
        /// <summary>A message that could not be read: its key and why (not JSON, a required field missing).</summary>
        public event Action<string, Exception> MessageFailed;

        /// <summary>A client on a session of your own (call its Poll or StartReceiving; Dispose leaves it open).</summary>
        public KinescoreClient(ZenohSession zenoh)
        {
            if (zenoh == null) throw new ArgumentNullException("zenoh");
            Zenoh = zenoh;
        }

        KinescoreClient(ZenohSession zenoh, bool ownsSession) : this(zenoh)
        {
            this.ownsSession = ownsSession;
        }

        /// <summary>Opens a Zenoh session to `endpoint` (client mode: to `kinescore serve --listen` or a router).
        /// `receiveOnThread`: raise the events on a background thread; otherwise call Poll().</summary>
        public static KinescoreClient Connect(string endpoint = DefaultEndpoint, string mode = "client", bool receiveOnThread = false)
        {
            ZenohSession zenoh = ZenohSession.Open(ZenohSession.Config(mode, new[] { endpoint }));
            if (receiveOnThread) zenoh.StartReceiving();
            return new KinescoreClient(zenoh, true);
        }

        /// <summary>Raises the events of the messages received since the last call, on this thread; returns
        /// how many. Call it once per frame (Unity's Update, Godot's _Process) unless receiving on a thread.</summary>
        public int Poll(int maxMessages = 1000)
        {
            return Zenoh.Poll(maxMessages);
        }

        /// <summary>Subscribes to the reps, events, status and summaries of one session, or of all of them
        /// ("*"); `frames` adds the per-frame results (up to the sensor's rate, 30 a second).</summary>
        public void Listen(string sessionId = "*", bool frames = false)
        {
            string root = "kinescore/session/" + sessionId + "/";
            Subscribe(root + "rep", Rep.FromJson, () => RepReceived);
            Subscribe(root + "event", SessionEvent.FromJson, () => EventReceived);
            Subscribe(root + "status", Status.FromJson, () => StatusReceived);
            Subscribe(root + "summary", Summary.FromJson, () => SummaryReceived);
            if (frames) Subscribe(root + "frame", FrameResult.FromJson, () => FrameReceived);
        }

        void Subscribe<T>(string key, Func<object, T> read, Func<Action<T>> handlers)
        {
            subscriptions.Add(Zenoh.Subscribe(key, (sampleKey, payload) =>
            {
                T message;
                try
                {
                    message = read(Json.Parse(payload));
                }
                catch (Exception error)
                {
                    if (error is FormatException || error is ArgumentException) Raise(MessageFailed, sampleKey, error);
                    else throw;
                    return;
                }
                Raise(handlers(), message);
            }));
        }

        static void Raise<T>(Action<T> handler, T message)
        {
            if (handler != null) handler(message);
        }

        static void Raise(Action<string, Exception> handler, string key, Exception error)
        {
            if (handler != null) handler(key, error);
            else Console.Error.WriteLine(key + ": cannot decode: " + error.Message);
        }

        /// <summary>Starts a session of `exercise` on `sensorId`. `set` customises the profile (dotted field →
        /// value: "reps" → 12, "target_rom.knee_angle_r" → 90.0). Throws KinescoreException when refused.</summary>
        public StartReply StartSession(string sensorId, string exercise, IDictionary<string, object> set = null,
            string sessionId = null, double? heightM = null, double timeoutS = 10)
        {
            var request = new Dictionary<string, object> { { "sensor_id", sensorId }, { "exercise", exercise } };
            if (set != null) request["set"] = set;
            if (sessionId != null) request["session_id"] = sessionId;
            if (heightM.HasValue) request["height_m"] = heightM.Value;
            return StartReply.FromJson(Control("kinescore/control/start", request, timeoutS));
        }

        /// <summary>Stops a session and returns its final summary.</summary>
        public Summary StopSession(string sessionId, double timeoutS = 10)
        {
            var request = new Dictionary<string, object> { { "session_id", sessionId } };
            return Summary.FromJson(Control("kinescore/control/stop", request, timeoutS));
        }

        /// <summary>The summary of a session the service knows (running or finished), or of all ("*").</summary>
        public List<Summary> Summaries(string sessionId = "*", double timeoutS = 5)
        {
            var summaries = new List<Summary>();
            foreach (Reply reply in Zenoh.Get("kinescore/session/" + sessionId + "/summary", null, TimeSpan.FromSeconds(timeoutS)))
                if (reply.Ok) summaries.Add(Summary.FromJson(Json.Parse(reply.Payload)));
            return summaries;
        }

        /// <summary>The exercises the service runs.</summary>
        public List<Profile> Profiles(double timeoutS = 5)
        {
            foreach (Reply reply in Zenoh.Get("kinescore/profiles", null, TimeSpan.FromSeconds(timeoutS)))
                if (reply.Ok) return Profile.ListFromJson(Json.Parse(reply.Payload));
            throw new KinescoreException("no_reply", "no kinescore service answered kinescore/profiles within " + timeoutS + " s");
        }

        object Control(string key, Dictionary<string, object> request, double timeoutS)
        {
            // A query sent before the service's queryable is known (a session that has just connected)
            // finds nobody and returns at once with no reply: ask again until the deadline. No reply means
            // no service received the request, so asking again is safe.
            byte[] body = Encoding.UTF8.GetBytes(Json.Write(request));
            DateTime deadline = DateTime.UtcNow.AddSeconds(timeoutS);
            while (true)
            {
                TimeSpan left = deadline - DateTime.UtcNow;
                List<Reply> replies = Zenoh.Get(key, body, left > TimeSpan.FromMilliseconds(100) ? left : TimeSpan.FromMilliseconds(100));
                if (replies.Count > 0)
                {
                    object answer = Json.Parse(replies[0].Payload);
                    if (!replies[0].Ok) throw KinescoreException.FromJson(answer);
                    return answer;
                }
                if (DateTime.UtcNow >= deadline.AddMilliseconds(-100))
                    throw new KinescoreException("no_reply", "no kinescore service answered " + key + " within " + timeoutS + " s");
                Thread.Sleep(100);
            }
        }

        /// <summary>Undeclares this client's subscriptions, and closes the Zenoh session if Connect opened it.</summary>
        public void Dispose()
        {
            foreach (Subscription subscription in subscriptions) subscription.Dispose();
            subscriptions.Clear();
            if (ownsSession) Zenoh.Dispose();
        }
    }
}
