// The kinescore messages a game reads (docs/protocol.md), read from the JSON tree of Json.Parse.
//
// The protocol grows by adding fields and event types without a new schema version, so a reader here
// takes the fields it knows, ignores the others (they stay in `Raw`) and maps an event type it does
// not know to EventKind.Unknown instead of failing. A missing required field or a field of the wrong
// type is a FormatException naming the field, e.g. "rep.index: expected a number, got string".

using System;
using System.Collections.Generic;

namespace Kinescore
{
    /// <summary>Typed access to one JSON object, with the path of the object for error messages.</summary>
    public sealed class JsonFields
    {
        readonly IDictionary<string, object> map;
        readonly string where;

        public JsonFields(object value, string where)
        {
            map = value as IDictionary<string, object>;
            this.where = where;
            if (map == null) throw new FormatException(where + ": expected an object, got " + Describe(value));
        }

        public IDictionary<string, object> Raw { get { return map; } }

        public bool Has(string name)
        {
            object value;
            return map.TryGetValue(name, out value) && value != null;
        }

        object Required(string name)
        {
            object value;
            if (!map.TryGetValue(name, out value) || value == null) throw new FormatException(where + "." + name + ": missing");
            return value;
        }

        FormatException Wrong(string name, string expected, object value)
        {
            return new FormatException(where + "." + name + ": expected " + expected + ", got " + Describe(value));
        }

        public string String(string name)
        {
            object value = Required(name);
            var s = value as string;
            if (s == null) throw Wrong(name, "a string", value);
            return s;
        }

        public string OptString(string name)
        {
            return Has(name) ? String(name) : null;
        }

        public double Number(string name)
        {
            object value = Required(name);
            if (!(value is double)) throw Wrong(name, "a number", value);
            return (double)value;
        }

        public double? OptNumber(string name)
        {
            return Has(name) ? Number(name) : (double?)null;
        }

        public int Int(string name)
        {
            double value = Number(name);
            if (value != Math.Floor(value) || Math.Abs(value) > int.MaxValue) throw Wrong(name, "an integer", value);
            return (int)value;
        }

        public int OptInt(string name, int fallback)
        {
            return Has(name) ? Int(name) : fallback;
        }

        public bool Bool(string name)
        {
            object value = Required(name);
            if (!(value is bool)) throw Wrong(name, "true or false", value);
            return (bool)value;
        }

        public bool OptBool(string name, bool fallback)
        {
            return Has(name) ? Bool(name) : fallback;
        }

        public JsonFields Object(string name)
        {
            return new JsonFields(Required(name), where + "." + name);
        }

        public JsonFields OptObject(string name)
        {
            return Has(name) ? Object(name) : null;
        }

        /// <summary>An object of numbers (angles by coordinate name, ...); missing or null: empty.</summary>
        public Dictionary<string, double> NumberMap(string name)
        {
            var result = new Dictionary<string, double>(StringComparer.Ordinal);
            if (!Has(name)) return result;
            JsonFields fields = Object(name);
            foreach (var entry in fields.map)
                if (entry.Value != null) result[entry.Key] = fields.Number(entry.Key);
            return result;
        }

        /// <summary>The items of an array field; missing or null: empty.</summary>
        public List<object> Array(string name)
        {
            if (!Has(name)) return new List<object>();
            var list = map[name] as List<object>;
            if (list == null) throw Wrong(name, "an array", map[name]);
            return list;
        }

        public List<T> Objects<T>(string name, Func<JsonFields, T> read)
        {
            var result = new List<T>();
            List<object> items = Array(name);
            for (int i = 0; i < items.Count; i++) result.Add(read(new JsonFields(items[i], where + "." + name + "[" + i + "]")));
            return result;
        }

        public List<string> Strings(string name)
        {
            var result = new List<string>();
            List<object> items = Array(name);
            for (int i = 0; i < items.Count; i++)
            {
                var s = items[i] as string;
                if (s == null) throw new FormatException(where + "." + name + "[" + i + "]: expected a string, got " + Describe(items[i]));
                result.Add(s);
            }
            return result;
        }

        static string Describe(object value)
        {
            if (value == null) return "null";
            if (value is string) return "string";
            if (value is double) return "number";
            if (value is bool) return "bool";
            if (value is List<object>) return "array";
            if (value is IDictionary<string, object>) return "object";
            return value.GetType().Name;
        }
    }

    /// <summary>One compensation penalty taken off a repetition's score.</summary>
    public sealed class Penalty
    {
        public string Name { get; private set; }
        public string Coordinate { get; private set; }
        public double? Excursion { get; private set; }
        public double? Threshold { get; private set; }
        public double Points { get; private set; }

        public static Penalty Read(JsonFields f)
        {
            return new Penalty
            {
                Name = f.String("name"),
                Coordinate = f.OptString("coordinate"),
                Excursion = f.OptNumber("excursion"),
                Threshold = f.OptNumber("threshold"),
                Points = f.Number("points"),
            };
        }
    }

    /// <summary>The parts of a score, 0-100 each, null where they do not apply.</summary>
    public sealed class ScoreParts
    {
        public double? Total { get; private set; }
        public double? Rom { get; private set; }
        public double? Tempo { get; private set; }
        public double? Symmetry { get; private set; }
        public double? Hold { get; private set; }
        public List<Penalty> Penalties { get; private set; }

        public static ScoreParts Read(JsonFields f)
        {
            return new ScoreParts
            {
                Total = f.OptNumber("total"),
                Rom = f.OptNumber("rom"),
                Tempo = f.OptNumber("tempo"),
                Symmetry = f.OptNumber("symmetry"),
                Hold = f.OptNumber("hold"),
                Penalties = f.Objects("penalties", Penalty.Read),
            };
        }
    }

    /// <summary>`kinescore/session/{id}/rep`: one repetition, counted or partial; also a summary's entry.</summary>
    public sealed class Rep
    {
        public string SessionId { get; private set; }
        public string Exercise { get; private set; }
        /// <summary>Counts every repetition of the session from 1, both sides and partials included.</summary>
        public int Index { get; private set; }
        /// <summary>"left", "right" or "both".</summary>
        public string Side { get; private set; }
        public double? TStart { get; private set; }
        public double? TEnd { get; private set; }
        public double? TPeak { get; private set; }
        public double? Duration { get; private set; }
        /// <summary>Range of motion per joint of interest, degrees.</summary>
        public Dictionary<string, double> Rom { get; private set; }
        public bool Partial { get; private set; }
        public double? Score { get; private set; }
        public ScoreParts ScoreParts { get; private set; }
        /// <summary>Every field as received, those newer than this library included.</summary>
        public IDictionary<string, object> Raw { get; private set; }

        public static Rep FromJson(object json) { return Read(new JsonFields(json, "rep"), null); }

        /// <summary>Reads a rep; `sessionId` fills in the id of a summary's entry, which has none.</summary>
        public static Rep Read(JsonFields f, string sessionId)
        {
            JsonFields parts = f.OptObject("score_parts");
            return new Rep
            {
                SessionId = f.Has("session_id") ? f.String("session_id") : sessionId,
                Exercise = f.OptString("exercise"),
                Index = f.Int("index"),
                Side = f.String("side"),
                TStart = f.OptNumber("t_start"),
                TEnd = f.OptNumber("t_end"),
                TPeak = f.OptNumber("t_peak"),
                Duration = f.OptNumber("duration"),
                Rom = f.NumberMap("rom"),
                Partial = f.OptBool("partial", false),
                Score = f.OptNumber("score"),
                ScoreParts = parts == null ? null : ScoreParts.Read(parts),
                Raw = f.Raw,
            };
        }
    }

    /// <summary>`kinescore/session/{id}/status`: where a session is.</summary>
    public sealed class Status
    {
        public string SessionId { get; private set; }
        public string Exercise { get; private set; }
        public string SensorId { get; private set; }
        /// <summary>"waiting", "running" or "finished".</summary>
        public string State { get; private set; }
        public int RepsDone { get; private set; }
        public int RepsTarget { get; private set; }
        /// <summary>Mean score of the counted repetitions so far; null before the first.</summary>
        public double? Score { get; private set; }
        public double? T { get; private set; }
        public IDictionary<string, object> Raw { get; private set; }

        public bool Finished { get { return State == "finished"; } }

        public static Status FromJson(object json)
        {
            var f = new JsonFields(json, "status");
            return new Status
            {
                SessionId = f.String("session_id"),
                Exercise = f.OptString("exercise"),
                SensorId = f.OptString("sensor_id"),
                State = f.String("state"),
                RepsDone = f.Int("reps_done"),
                RepsTarget = f.Int("reps_target"),
                Score = f.OptNumber("score"),
                T = f.OptNumber("t"),
                Raw = f.Raw,
            };
        }
    }

    /// <summary>The event types this library knows; anything newer is Unknown (switch on Type to see it).</summary>
    public enum EventKind
    {
        Unknown,
        RepStarted,
        SetCompleted,
        HoldAchieved,
        FilterReinitialised,
        TrackingLost,
        TrackingRegained,
        ClockReset,
        FrameRejected,
    }

    /// <summary>`kinescore/session/{id}/event`: everything that is not a rep, with a `type`.</summary>
    public sealed class SessionEvent
    {
        static readonly Dictionary<string, EventKind> Kinds = new Dictionary<string, EventKind>(StringComparer.Ordinal)
        {
            { "rep_started", EventKind.RepStarted },
            { "set_completed", EventKind.SetCompleted },
            { "hold_achieved", EventKind.HoldAchieved },
            { "filter_reinitialised", EventKind.FilterReinitialised },
            { "tracking_lost", EventKind.TrackingLost },
            { "tracking_regained", EventKind.TrackingRegained },
            { "clock_reset", EventKind.ClockReset },
            { "frame_rejected", EventKind.FrameRejected },
        };

        public string SessionId { get; private set; }
        /// <summary>The type as sent ("rep_started", ..., or one newer than this library; null if absent).</summary>
        public string Type { get; private set; }
        public EventKind Kind { get; private set; }
        /// <summary>Stream time the event was emitted (null for a frame rejected before its time was read).</summary>
        public double? T { get; private set; }
        /// <summary>The event's own fields (index, side, reason, ...), read with Fields.Number("index") etc.</summary>
        public JsonFields Fields { get; private set; }

        public static SessionEvent FromJson(object json)
        {
            var f = new JsonFields(json, "event");
            JsonFields e = f.Object("event");
            string type = e.OptString("type");
            EventKind kind;
            if (type == null || !Kinds.TryGetValue(type, out kind)) kind = EventKind.Unknown;
            return new SessionEvent
            {
                SessionId = f.String("session_id"),
                Type = type,
                Kind = kind,
                T = e.OptNumber("t"),
                Fields = e,
            };
        }
    }

    /// <summary>`kinescore/session/{id}/frame`: the result of one frame (angles for an avatar, quality).</summary>
    public sealed class FrameResult
    {
        public string SessionId { get; private set; }
        public double T { get; private set; }
        public Dictionary<string, double> AnglesDeg { get; private set; }
        public Dictionary<string, double> PelvisPositionM { get; private set; }
        public Dictionary<string, double> LengthsM { get; private set; }
        public bool PredictedOnly { get; private set; }
        public bool Skipped { get; private set; }
        public string Error { get; private set; }
        public IDictionary<string, object> Raw { get; private set; }

        public static FrameResult FromJson(object json)
        {
            var f = new JsonFields(json, "frame");
            JsonFields quality = f.OptObject("quality");
            return new FrameResult
            {
                SessionId = f.String("session_id"),
                T = f.Number("t"),
                AnglesDeg = f.NumberMap("angles_deg"),
                PelvisPositionM = f.NumberMap("pelvis_position_m"),
                LengthsM = f.NumberMap("lengths_m"),
                PredictedOnly = quality != null && quality.OptBool("predicted_only", false),
                Skipped = f.OptBool("skipped", false),
                Error = f.OptString("error"),
                Raw = f.Raw,
            };
        }
    }

    /// <summary>`kinescore/session/{id}/summary`: the whole session (a get, or published when it ends).</summary>
    public sealed class Summary
    {
        public string SessionId { get; private set; }
        public string Exercise { get; private set; }
        public string SensorId { get; private set; }
        public string State { get; private set; }
        public int Frames { get; private set; }
        public int FramesUsed { get; private set; }
        public double? DurationS { get; private set; }
        public int RepsTarget { get; private set; }
        public int Counted { get; private set; }
        /// <summary>Number of partial repetitions.</summary>
        public int PartialCount { get; private set; }
        public List<Rep> Reps { get; private set; }
        public Dictionary<string, double> RomMean { get; private set; }
        public Dictionary<string, double> RomBest { get; private set; }
        public Dictionary<string, double> TargetRom { get; private set; }
        public double? ScoreMean { get; private set; }
        public double? ScoreBest { get; private set; }
        public IDictionary<string, object> Raw { get; private set; }

        public static Summary FromJson(object json)
        {
            var f = new JsonFields(json, "summary");
            string id = f.String("session_id");
            return new Summary
            {
                SessionId = id,
                Exercise = f.OptString("exercise"),
                SensorId = f.OptString("sensor_id"),
                State = f.OptString("state"),
                Frames = f.OptInt("frames", 0),
                FramesUsed = f.OptInt("frames_used", 0),
                DurationS = f.OptNumber("duration_s"),
                RepsTarget = f.OptInt("reps_target", 0),
                Counted = f.OptInt("counted", 0),
                PartialCount = f.OptInt("partial", 0),
                Reps = f.Objects("reps", r => Rep.Read(r, id)),
                RomMean = f.NumberMap("rom_mean"),
                RomBest = f.NumberMap("rom_best"),
                TargetRom = f.NumberMap("target_rom"),
                ScoreMean = f.OptNumber("score_mean"),
                ScoreBest = f.OptNumber("score_best"),
                Raw = f.Raw,
            };
        }
    }

    /// <summary>The ok reply to a start request.</summary>
    public sealed class StartReply
    {
        public string SessionId { get; private set; }
        public string SensorId { get; private set; }
        public string Exercise { get; private set; }

        public static StartReply FromJson(object json)
        {
            var f = new JsonFields(json, "start_reply");
            return new StartReply { SessionId = f.String("session_id"), SensorId = f.OptString("sensor_id"), Exercise = f.OptString("exercise") };
        }
    }

    /// <summary>One exercise the service runs (`kinescore/profiles`).</summary>
    public sealed class Profile
    {
        public string Id { get; private set; }
        public string Name { get; private set; }
        public string Description { get; private set; }
        public string Sides { get; private set; }
        public List<string> JointsOfInterest { get; private set; }
        public Dictionary<string, double> TargetRom { get; private set; }
        public int Reps { get; private set; }
        public IDictionary<string, object> Raw { get; private set; }

        public static List<Profile> ListFromJson(object json)
        {
            return new JsonFields(json, "profiles").Objects("profiles", f => new Profile
            {
                Id = f.String("id"),
                Name = f.OptString("name"),
                Description = f.OptString("description"),
                Sides = f.OptString("sides"),
                JointsOfInterest = f.Strings("joints_of_interest"),
                TargetRom = f.NumberMap("target_rom"),
                Reps = f.OptInt("reps", 0),
                Raw = f.Raw,
            });
        }
    }

    /// <summary>A control query the service refused (its error reply), or no service answering it.</summary>
    public sealed class KinescoreException : Exception
    {
        /// <summary>bad_request, unknown_exercise, bad_profile, session_exists, unknown_session, internal;
        /// "no_reply" when no service answered in time.</summary>
        public string Code { get; private set; }

        public KinescoreException(string code, string message) : base(message) { Code = code; }

        public static KinescoreException FromJson(object json)
        {
            var f = new JsonFields(json, "error");
            return new KinescoreException(f.OptString("code") ?? "internal", f.OptString("error") ?? "the service refused the request");
        }
    }
}
